// The bag tests' recordings (bag_fixtures.hpp).

#include "support/bag_fixtures.hpp"

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <variant>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "lidarq/io.hpp"
#include "support/test_env.hpp"

namespace lidarq::test {

const Frames& test_frames() {
  static const Frames frames = [] {
    Frames f;
    for (const char* name : {"kitti_fov_crop/000008.bin",
                             "nuscenes_hdl32/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin",
                             "radiate_fog_hdl32/velo_lidar/000018.csv"}) {
      f.bins.push_back(data_path(name));
      auto c = read_frame(f.bins.back());
      if (c && std::holds_alternative<PointCloud>(*c)) f.clouds.push_back(std::get<PointCloud>(std::move(c).value()));
    }
    return f;
  }();
  return frames;
}

namespace {

/// Frame i's PointCloud2 message at stamp `t`.
using MakeCloud2 = std::function<Cloud2(std::size_t i, int64_t t)>;

/// The messages `make` gives for the first n frames, on /points, each with a std_msgs/String on
/// /chatter after it.
std::vector<BagRecord> records_from(const Frames& f, ros::MessageEncoding e, std::size_t n,
                                    const MakeCloud2& make) {
  std::vector<BagRecord> out;
  for (std::size_t i = 0; i < n && i < f.clouds.size(); ++i) {
    const int64_t t = stamp_of(static_cast<int>(i));
    const Cloud2 m = make(i, t);
    if (e == ros::MessageEncoding::cdr) {
      out.push_back({"/points", "sensor_msgs/msg/PointCloud2", t, serialize_cdr(m)});
      out.push_back({"/chatter", "std_msgs/msg/String", t + 1, std::string("\0\1\0\0\3\0\0\0hi\0", 11)});
    } else {
      out.push_back({"/points", "sensor_msgs/PointCloud2", t, serialize_ros1(m)});
      out.push_back({"/chatter", "std_msgs/String", t + 1, std::string("\2\0\0\0hi", 6)});
    }
  }
  return out;
}

/// `m` with a float32 field `name` appended to every point, point i's value values[i].
Cloud2 with_float_field(Cloud2 m, const std::string& name, const std::vector<float>& values) {
  const uint32_t step = m.point_step + 4;
  std::string data;
  data.reserve(std::size_t{step} * m.width);
  for (uint32_t i = 0; i < m.width; ++i) {
    data.append(m.data, std::size_t{i} * m.point_step, m.point_step);
    data.append(reinterpret_cast<const char*>(&values[i]), 4);
  }
  m.fields.push_back({name, m.point_step, 7, 1});
  m.point_step = step;
  m.row_step = step * m.width;
  m.data = std::move(data);
  return m;
}

}  // namespace

std::vector<BagRecord> records_of(const Frames& f, ros::MessageEncoding e, std::size_t n) {
  return records_from(f, e, n, [&](std::size_t i, int64_t t) {
    return cloud2_of(f.clouds[i], static_cast<int32_t>(t / 1000000000), t % 1000000000);
  });
}

std::vector<BagRecord> records_with_field(const Frames& f, ros::MessageEncoding e,
                                          const std::string& field) {
  return records_from(f, e, f.clouds.size(), [&](std::size_t i, int64_t t) {
    PointCloud other = f.clouds[i];
    for (float& v : other.intensity) v = v * 0.5f + 1.0f;
    return with_float_field(
        cloud2_of(other, static_cast<int32_t>(t / 1000000000), t % 1000000000), field,
        f.clouds[i].intensity);
  });
}

std::string write_mcap(const std::string& name, const std::vector<BagRecord>& records,
                       McapWriter::Options options) {
  McapWriter w(options);
  std::map<std::string, uint16_t> channels;
  for (const auto& r : records)
    if (!channels.count(r.topic)) channels[r.topic] = w.add_channel(r.topic, r.type);
  for (const auto& r : records) w.add_message(channels[r.topic], static_cast<uint64_t>(r.time_ns), r.data);
  const std::string path = fixture(name);
  std::ofstream(path, std::ios::binary) << w.finish();
  return path;
}

std::string two_cloud_topics_mcap(const std::string& name) {
  auto records = records_of(test_frames(), ros::MessageEncoding::cdr, 2);
  auto second = records.front();
  second.topic = "/points_front";
  records.push_back(second);
  return write_mcap(name, records, {});
}

namespace {

// FNV-1a over what makes a ROS 1 test bag: its records, its compression and the writer script,
// so a cached bag is used only for exactly the bag it was written as.
uint64_t ros1_bag_key(const std::vector<BagRecord>& records, const std::string& compression) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const std::string& bytes) {
    for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
    h = (h ^ 0xff) * 1099511628211ull;  // a separator, so "ab" + "c" differs from "a" + "bc"
  };
  for (const auto& r : records) {
    mix(r.topic);
    mix(r.type);
    mix(std::to_string(r.time_ns));
    mix(r.data);
  }
  mix(compression);
  std::ifstream script(LIDARQ_ROS1_WRITER, std::ios::binary);
  mix(std::string(std::istreambuf_iterator<char>(script), {}));
  return h;
}

}  // namespace

std::string cached_ros1_bag(const std::string& name, const std::vector<BagRecord>& records,
                            const std::string& compression) {
  namespace fs = std::filesystem;
  // python3-rosbag takes about a second a bag, and ctest runs each test in its own process:
  // the bag is written once per build (in LIDARQ_TEST_CACHE_DIR) and copied from there.
  const std::string path = fixture(name);
  const fs::path cached =
      fs::path(LIDARQ_TEST_CACHE_DIR) /
      fmt::format("ros1-{}-{:016x}.bag", compression, ros1_bag_key(records, compression));
  std::error_code ec;
  bool ok = fs::copy_file(cached, path, fs::copy_options::overwrite_existing, ec);
  if (!ok) {
    auto st = write_ros1_bags({{path, compression}}, records);
    EXPECT_TRUE(st.ok()) << st.error().message;
    ok = st.ok();
    // Another test process may be writing the same bag: each writes its own temporary and
    // renames it into place, which is atomic, so a reader sees a whole bag or none.
    if (ok) {
      fs::create_directories(cached.parent_path(), ec);
      const fs::path tmp = cached.string() + fmt::format(".{}.tmp", ::getpid());
      if (fs::copy_file(path, tmp, fs::copy_options::overwrite_existing, ec))
        fs::rename(tmp, cached, ec);
    }
  }
  return ok ? path : std::string();
}

std::string ros1_fixture(const std::string& compression) {
  static std::map<std::string, std::string> written;
  if (!written.count(compression))
    written[compression] =
        cached_ros1_bag("run_" + compression + ".bag",
                        records_of(test_frames(), ros::MessageEncoding::ros1), compression);
  return written[compression];
}

std::string split_rosbag2(const std::string& name, const std::string& storage,
                          const std::vector<BagRecord>& records, std::size_t split) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(temp_dir()) / name;
  fs::create_directories(dir);
  const std::vector<BagRecord> parts[2] = {
      {records.begin(), records.begin() + static_cast<std::ptrdiff_t>(split)},
      {records.begin() + static_cast<std::ptrdiff_t>(split), records.end()}};
  const std::string ext = storage == "mcap" ? ".mcap" : ".db3";
  for (int i = 0; i < 2; ++i) {
    const std::string file = "run_" + std::to_string(i) + ext;
    if (storage == "mcap") {
      write_mcap((fs::path(name) / file).string(), parts[i], {});
    } else if (!write_rosbag2_sqlite((dir / file).string(), parts[i])) {
      return {};
    }
  }
  // rosbag2's metadata.yaml (version 5), as `ros2 bag record --max-bag-size` leaves it.
  std::ofstream meta(dir / "metadata.yaml", std::ios::trunc);
  meta << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: "
       << (storage == "mcap" ? "mcap" : "sqlite3") << "\n  relative_file_paths:\n    - run_0"
       << ext << "\n    - run_1" << ext << "\n  message_count: " << records.size() << "\n";
  return meta ? dir.string() : std::string();
}

}  // namespace lidarq::test
