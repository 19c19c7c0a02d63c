// Bounded resources: what the tool does with inputs at and past the sizes it is built for.
//   - a 10-million-point .bin (160 MB) through `lidarq score`: scored, and the process's peak
//     RSS stays under 2.5x the file plus 200 MB (the file's bytes and the cloud, 2x, are the
//     bulk; see docs/ROBUSTNESS.md);
//   - a 4096 x 4096 range image (.npy, 128 MB) through `lidarq score --backend cpu`: scored;
//   - 100,000 tiny files read one after another with read_frame under RLIMIT_NOFILE 32 in a
//     child: no descriptor is kept, none fails (read_frame itself, the read `lidarq scan`
//     does for each frame, rather than 100,000 runs of the command);
//   - headers that claim 2^31 points (PCD ascii/binary/binary_compressed, PLY, NPY) in files
//     of about 1 kB: refused with a message naming the size problem, by a child whose address
//     space is capped at 256 MB above what it already maps, so an attempt to allocate for
//     the claim would fail the test (under ASan, whose shadow maps terabytes, the cap is off and
//     only the message is checked).
// The large files live in this process's temp dir and are deleted by the test that made them.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "io/file_bytes.hpp"
#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "support/test_env.hpp"

extern char** environ;

namespace lidarq {
namespace {

namespace fs = std::filesystem;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif
#else
constexpr bool kAsan = false;
#endif

struct Measured {
  int exit_code = -1;
  long peak_rss_kb = 0;
  std::string out, err;
};

// Runs the CLI with `args` as its own child (not through a shell), so that wait4's rusage is
// the CLI's own peak RSS.
Measured run_measured(const std::vector<std::string>& args) {
  const fs::path dir = test::temp_dir();
  const std::string out = (dir / "measured.out").string(), err = (dir / "measured.err").string();
  std::vector<std::string> argv_s = {LIDARQ_CLI};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid = -1;
  Measured m;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return m;
  int status = 0;
  struct rusage ru {};
  if (wait4(pid, &status, 0, &ru) != pid) return m;
  m.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  m.peak_rss_kb = ru.ru_maxrss;
  auto o = io::read_file(out), e = io::read_file(err);
  if (o) m.out = *o;
  if (e) m.err = *e;
  return m;
}

// Runs `body` in a forked child and returns its exit status (128 + signal when it died).
template <class F>
int in_child(F body) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) _exit(body());
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST(Resources, TenMillionPointFileIsScoredWithinAMemoryBound) {
  constexpr std::size_t kPoints = 10'000'000;
  const fs::path path = fs::path(test::temp_dir()) / "ten_million.bin";
  {
    // Points on a sphere of radius 5..55 m around the sensor: every one projects.
    std::vector<float> rec(4 * kPoints);
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> az(-3.14159f, 3.14159f), el(-0.4f, 0.04f), r(5, 55);
    for (std::size_t i = 0; i < kPoints; ++i) {
      const float a = az(rng), e = el(rng), d = r(rng);
      rec[4 * i] = d * std::cos(e) * std::cos(a);
      rec[4 * i + 1] = d * std::cos(e) * std::sin(a);
      rec[4 * i + 2] = d * std::sin(e);
      rec[4 * i + 3] = 0.3f;
    }
    ASSERT_TRUE(io::write_file(path.string(), {reinterpret_cast<const char*>(rec.data()),
                                               rec.size() * sizeof(float)}));
  }
  const double file_mb = static_cast<double>(fs::file_size(path)) / (1 << 20);
  Measured m = run_measured({"score", "--backend", "cpu", path.string()});
  fs::remove(path);
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_NE(m.out.find("\"score\":"), std::string::npos) << m.out;
  EXPECT_EQ(m.out.find("\"score\":null"), std::string::npos) << m.out;
  const double peak_mb = m.peak_rss_kb / 1024.0;
  std::printf("10M points (%.0f MB): lidarq score peak RSS %.0f MB\n", file_mb, peak_mb);
  // ASan's shadow memory and quarantine make the number meaningless there.
  if (!kAsan) EXPECT_LT(peak_mb, 2.5 * file_mb + 200) << "file " << file_mb << " MB";
}

TEST(Resources, LargestRangeImageIsScored) {
  ImageGeometry g;
  g.rows = 4096;
  g.cols = 4096;
  RangeImage im = RangeImage::empty(g);
  for (std::size_t i = 0; i < im.range.size(); ++i) {
    im.range[i] = 10.0f + static_cast<float>((i * 2654435761u) % 1000) * 0.01f;
    im.intensity[i] = 0.5f;
  }
  const fs::path path = fs::path(test::temp_dir()) / "large.npy";
  ASSERT_TRUE(write_npy(path.string(), im));
  im = RangeImage{};  // the child's memory is what is measured
  Measured m = run_measured({"score", "--backend", "cpu", path.string()});
  fs::remove(path);
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_NE(m.out.find("\"score\":"), std::string::npos) << m.out;
  EXPECT_EQ(m.out.find("\"score\":null"), std::string::npos) << m.out;
  std::printf("4096x4096 .npy (128 MB): lidarq score --backend cpu peak RSS %.0f MB\n",
              m.peak_rss_kb / 1024.0);
}

TEST(Resources, HundredThousandTinyFilesKeepNoDescriptor) {
  constexpr int kFiles = 100'000;
  const fs::path dir = fs::path(test::temp_dir()) / "tiny";
  fs::create_directories(dir);
  const float point[4] = {10.0f, 1.0f, -1.0f, 0.5f};
  const std::string_view bytes(reinterpret_cast<const char*>(point), sizeof point);
  for (int i = 0; i < kFiles; ++i)
    ASSERT_TRUE(io::write_file((dir / (std::to_string(i) + ".bin")).string(), bytes)) << i;
  const int status = in_child([&] {
    struct rlimit few {32, 32};
    if (setrlimit(RLIMIT_NOFILE, &few) != 0) return 3;
    for (int i = 0; i < kFiles; ++i) {
      auto f = read_frame((dir / (std::to_string(i) + ".bin")).string());
      if (!f || std::get<PointCloud>(*f).size() != 1) {
        std::fprintf(stderr, "file %d: %s\n", i, f ? "wrong size" : f.error().message.c_str());
        return 1;
      }
    }
    return 0;
  });
  fs::remove_all(dir);
  EXPECT_EQ(status, 0);
}

// A ~1 kB file whose header claims 2^31 points (or 2^31 pixels), and the words its error must
// contain.
struct Claim {
  const char* name;
  std::string bytes;
  const char* says;
};

std::vector<Claim> huge_claims() {
  const std::string pad(900, '0');
  std::string pcd_head = "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
                         "COUNT 1 1 1 1\nWIDTH 2147483648\nHEIGHT 1\nPOINTS 2147483648\n";
  std::string packed = std::string("\x10\x00\x00\x00", 4) + std::string("\x00\x00\x00\x00", 4) + pad;
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\n"
                    "property float x\nproperty float y\nproperty float z\nend_header\n" + pad;
  std::string npy_dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (65536, 32768, 2), }";
  npy_dict.append(118 - npy_dict.size() - 1, ' ').push_back('\n');
  std::string npy = std::string("\x93NUMPY\x01\x00", 8) + char(npy_dict.size() & 0xFF) +
                    char(npy_dict.size() >> 8) + npy_dict + pad;
  return {
      {"claim.pcd", pcd_head + "DATA ascii\n" + pad, "truncated"},
      {"claim_binary.pcd", pcd_head + "DATA binary\n" + pad, "truncated"},
      {"claim_compressed.pcd", pcd_head + "DATA binary_compressed\n" + packed, "uncompressed size"},
      {"claim.ply", ply, "2147483648"},
      {"claim.npy", npy, "too large"},
  };
}

TEST(Resources, HeadersClaimingBillionsOfPointsAreRefusedBeforeAllocating) {
  const fs::path dir = test::temp_dir();
  for (const Claim& c : huge_claims()) {
    ASSERT_LT(c.bytes.size(), 1200u) << c.name;
    ASSERT_TRUE(io::write_file((dir / c.name).string(), c.bytes));
  }
  // Only the message here: the cap is checked in a child below.
  for (const Claim& c : huge_claims()) {
    const std::string path = (dir / c.name).string();
    auto f = read_frame(path);
    ASSERT_FALSE(f.ok()) << c.name;
    EXPECT_NE(f.error().message.find(path), std::string::npos) << f.error().message;
    EXPECT_NE(f.error().message.find(c.says), std::string::npos) << c.name << ": " << f.error().message;
  }
  if (kAsan) GTEST_SKIP() << "address-space cap not applicable under AddressSanitizer";
  const int status = in_child([&] {
    // The cap: what the process maps now plus 256 MB, far below the 32 GB a claim would need.
    long vm_kb = 0;
    std::ifstream st("/proc/self/status");
    for (std::string line; std::getline(st, line);)
      if (line.rfind("VmSize:", 0) == 0) vm_kb = std::stol(line.substr(7));
    if (vm_kb == 0) return 3;
    const rlim_t cap = static_cast<rlim_t>(vm_kb) * 1024 + (rlim_t{256} << 20);
    struct rlimit as {cap, cap};
    if (setrlimit(RLIMIT_AS, &as) != 0) return 4;
    for (const Claim& c : huge_claims()) {
      auto f = read_frame((dir / c.name).string());
      if (f.ok()) return 1;
    }
    return 0;
  });
  EXPECT_EQ(status, 0) << "a reader allocated for a claimed size (killed, or bad_alloc)";
}

TEST(Resources, CountsOfEmptyRowsDoNotSpin) {
  // An element with no properties has empty rows; 2^64 - 1 of them before the vertices must be
  // stepped over at once, not walked (the ascii reader used to loop on them).
  const std::string path = (fs::path(test::temp_dir()) / "empty_rows.ply").string();
  ASSERT_TRUE(io::write_file(path, "ply\nformat ascii 1.0\nelement nothing 18446744073709551615\n"
                                   "element vertex 1\nproperty float x\nproperty float y\n"
                                   "property float z\nend_header\n1 2 3\n"));
  auto f = read_frame(path);
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_EQ(std::get<PointCloud>(*f).size(), 1u);
}

}  // namespace
}  // namespace lidarq
