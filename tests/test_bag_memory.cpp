// Bags are read in bounded memory: a recording far larger than the address space the reader is
// allowed is scanned to the end. The file is sparse (a multi-gigabyte message on another topic
// is a hole), so the test writes only a few frames' worth of bytes.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "support/ros_writers.hpp"
#include "support/test_env.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define LIDARQ_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define LIDARQ_TEST_ASAN 1
#endif
#endif

namespace lidarq {
namespace {

constexpr int kFrames = 6;
constexpr uint64_t kHole = uint64_t{8} << 30;  // 8 GiB of another topic's message

/// This process's mapped address space in bytes (VmSize).
uint64_t address_space() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmSize:", 0) == 0) return std::stoull(line.substr(7)) * 1024;
  return 0;
}

/// An MCAP of kFrames copies of a frame on /points and, before its end, one kHole-byte message
/// on /big whose data is a hole in the file.
std::string write_sparse_mcap(const PointCloud& cloud) {
  test::McapWriter w({.chunked = false, .compression = "", .summary = false});
  const uint16_t points = w.add_channel("/points", "sensor_msgs/msg/PointCloud2");
  const uint16_t big = w.add_channel("/big", "sensor_msgs/msg/PointCloud2");
  const std::string msg = test::serialize_cdr(test::cloud2_of(cloud, 1, 2));
  for (int i = 0; i < kFrames; ++i) w.add_message(points, static_cast<uint64_t>(i), msg);
  const std::string file = w.finish();
  const std::size_t data_end = file.size() - 8 - 29 - 13;  // magic, footer, data end
  std::string head = std::string("\x05", 1);
  const uint64_t len = kHole;
  head.append(reinterpret_cast<const char*>(&len), 8);
  head.append(reinterpret_cast<const char*>(&big), 2);
  head.append(20, '\0');  // sequence, log_time, publish_time
  const std::string path = test::fixture("sparse.mcap");
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  EXPECT_GE(fd, 0);
  bool ok = ::write(fd, file.data(), data_end) == static_cast<ssize_t>(data_end) &&
            ::write(fd, head.data(), head.size()) == static_cast<ssize_t>(head.size()) &&
            ::lseek(fd, static_cast<off_t>(kHole - 22), SEEK_CUR) > 0 &&
            ::write(fd, file.data() + data_end, file.size() - data_end) ==
                static_cast<ssize_t>(file.size() - data_end);
  ::close(fd);
  EXPECT_TRUE(ok);
  return path;
}

TEST(BagMemory, ABagLargerThanTheAddressSpaceCapIsReadToTheEnd) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("kitti_fov_crop/000008.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok());
  const std::string path = write_sparse_mcap(*cloud);
#ifdef LIDARQ_TEST_ASAN
  const uint64_t budget = uint64_t{2} << 30;  // ASan's quarantine keeps freed frames
#else
  const uint64_t budget = uint64_t{384} << 20;
#endif
  ASSERT_LT(budget, kHole);
  std::fflush(nullptr);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const rlimit cap{address_space() + budget, address_space() + budget};
    if (::setrlimit(RLIMIT_AS, &cap) != 0) ::_exit(90);
#ifndef LIDARQ_TEST_ASAN
    // The cap holds: the hole's bytes could not be held (ASan would abort rather than fail).
    void* whole = std::malloc(kHole);
    if (whole != nullptr) ::_exit(96);
#endif
    SourceOptions options;
    options.bag.topic = "/points";
    auto source = open_frame_source(path, default_frame_setup(), options);
    if (!source) {
      std::fprintf(stderr, "%s\n", source.error().message.c_str());
      ::_exit(91);
    }
    int frames = 0;
    while (auto f = (*source)->next()) {
      if (!f->ok()) {
        std::fprintf(stderr, "%s\n", f->error().message.c_str());
        ::_exit(92);
      }
      if (std::get<PointCloud>((*f)->frame).size() != cloud->size()) ::_exit(93);
      ++frames;
    }
    auto summary = (*source)->summary_json();
    if (!summary || summary->find("\"/big\", \"type\": \"sensor_msgs/msg/PointCloud2\", "
                                  "\"messages\": 1") == std::string::npos)
      ::_exit(94);
    ::_exit(frames == kFrames ? 0 : 95);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "the reader died under a " << (budget >> 20) << " MiB cap";
  EXPECT_EQ(WEXITSTATUS(status), 0)
      << "90: no cap, 91: open failed, 92: a frame failed, 93: wrong frame, 94: summary, 95: count, "
         "96: the cap did not hold";
  std::remove(path.c_str());
}

}  // namespace
}  // namespace lidarq
