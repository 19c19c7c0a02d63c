// Bag sources recycle a caller's SourceFrame: reading with next_into into one frame gives the
// frames next() gives, nothing of one frame (more points, an intensity or ring field, a frame
// id) is left in the next, and once the buffers have grown (the first chunks of every prefetch
// slot) a steady frame allocates nothing: the cloud's arrays, the parsed message, the record's
// JSON and the readers' chunk, header and decompression buffers are all reused.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench/alloc_counter.hpp"
#include "io/ros/chunk_prefetch.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "support/bag_fixtures.hpp"
#include "support/ros_writers.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using ros::MessageEncoding;

constexpr int kSteadyFrames = 24;
// Frames read before counting: every prefetch slot (3 ahead + the one held) has loaded its
// first chunk, and the message, cloud and record buffers have grown to a frame.
constexpr int kWarmFrames = 8;
constexpr uint32_t kSteadyPoints = 5000;  // 80 KB a message: a ROS 1 chunk each (64 KiB threshold)

void put_f32(std::string& out, float v) { out.append(reinterpret_cast<const char*>(&v), 4); }
void put_f64(std::string& out, double v) { out.append(reinterpret_cast<const char*>(&v), 8); }
void put_u16(std::string& out, uint16_t v) { out.append(reinterpret_cast<const char*>(&v), 2); }

/// A synthetic spinning-sensor cloud of n points, its values different for every `seed`.
PointCloud synthetic_cloud(uint32_t n, int seed, bool rings) {
  PointCloud c;
  for (uint32_t i = 0; i < n; ++i) {
    const double a = 0.0123 * i + 0.37 * seed;
    const double r = 5.0 + 20.0 * std::fabs(std::sin(0.071 * i + seed));
    c.push_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)),
                static_cast<float>(-1.5 + 0.01 * (i % 64)),
                static_cast<float>((i * 7 + seed) % 255));
    if (rings) c.ring.push_back(static_cast<uint16_t>(i % 64));
  }
  return c;
}

/// An unorganized cloud of `c`'s points laid out as `fields` in `point_step` bytes, each point
/// written by `put(data, i)`.
template <class Put>
test::Cloud2 cloud2_as(const PointCloud& c, int32_t sec, std::vector<test::Cloud2::Field> fields,
                       uint32_t point_step, Put put) {
  test::Cloud2 m;
  m.sec = sec;
  m.width = static_cast<uint32_t>(c.size());
  m.fields = std::move(fields);
  m.point_step = point_step;
  m.row_step = m.point_step * m.width;
  for (std::size_t i = 0; i < c.size(); ++i) put(m.data, i);
  return m;
}

/// The `signal` with_signal writes for an intensity.
float signal_of(float intensity) { return intensity * 3.0f + 2.0f; }

/// `c` with only float32 x, y, z (no intensity field).
test::Cloud2 xyz_only(const PointCloud& c, int32_t sec) {
  return cloud2_as(c, sec, {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}}, 12,
                   [&](std::string& data, std::size_t i) {
                     put_f32(data, c.x[i]);
                     put_f32(data, c.y[i]);
                     put_f32(data, c.z[i]);
                   });
}

/// `c` as float64 x, y, z, float32 intensity and a uint16 `ring` field (the decoder's general
/// path, not the float32 one).
test::Cloud2 float64_with_ring(const PointCloud& c, int32_t sec) {
  test::Cloud2 m = cloud2_as(c, sec,
                             {{"x", 0, 8, 1},
                              {"y", 8, 8, 1},
                              {"z", 16, 8, 1},
                              {"intensity", 24, 7, 1},
                              {"ring", 28, 4, 1}},
                             30, [&](std::string& data, std::size_t i) {
                               put_f64(data, c.x[i]);
                               put_f64(data, c.y[i]);
                               put_f64(data, c.z[i]);
                               put_f32(data, c.intensity[i]);
                               put_u16(data, static_cast<uint16_t>(i % 32));
                             });
  m.frame_id = "lidar_top";
  return m;
}

/// `c` as float32 x, y, z, intensity and a float32 `signal` (3 x intensity + 2) after them,
/// then a uint16 ring when `rings`: the field --intensity-field names.
test::Cloud2 with_signal(const PointCloud& c, int32_t sec, bool rings) {
  std::vector<test::Cloud2::Field> fields = {
      {"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"intensity", 12, 7, 1}, {"signal", 16, 7, 1}};
  if (rings) fields.push_back({"ring", 20, 4, 1});
  return cloud2_as(c, sec, std::move(fields), rings ? 22 : 20,
                   [&](std::string& data, std::size_t i) {
                     for (float v : {c.x[i], c.y[i], c.z[i], c.intensity[i],
                                     signal_of(c.intensity[i])})
                       put_f32(data, v);
                     if (rings) put_u16(data, static_cast<uint16_t>(i % 64));
                   });
}

std::string serialize(const test::Cloud2& m, MessageEncoding e) {
  return e == MessageEncoding::cdr ? test::serialize_cdr(m) : test::serialize_ros1(m);
}

/// Frames on /variety that must not leak into each other, then kSteadyFrames alike on /steady,
/// and kSteadyFrames with a `signal` field on /named.
std::vector<test::BagRecord> records(MessageEncoding e) {
  const std::string type =
      e == MessageEncoding::cdr ? "sensor_msgs/msg/PointCloud2" : "sensor_msgs/PointCloud2";
  std::vector<test::BagRecord> out;
  int64_t t = 1700000000LL * 1000000000LL;
  auto add = [&](const std::string& topic, const test::Cloud2& m) {
    out.push_back({topic, type, t, serialize(m, e)});
    t += 100000000;
  };
  int32_t sec = 1700000000;
  // Many points with intensity and rings, then fewer without rings, then no intensity field.
  add("/variety", test::cloud2_of(synthetic_cloud(6000, 1, true), sec++, 111));
  add("/variety", test::cloud2_of(synthetic_cloud(1500, 2, false), sec++, 222));
  add("/variety", xyz_only(synthetic_cloud(3000, 3, false), sec++));
  // Organized: rows are rings; then the general decode path with a ring field.
  test::Cloud2 organized = test::cloud2_of(synthetic_cloud(4000, 4, false), sec++, 333);
  organized.height = 8;
  organized.width = 500;
  organized.row_step = organized.point_step * organized.width;
  add("/variety", organized);
  add("/variety", float64_with_ring(synthetic_cloud(2500, 5, false), sec++));
  // A frame that does not decode (no x field): an error, and the next frame is read.
  test::Cloud2 bad = test::cloud2_of(synthetic_cloud(100, 6, false), sec++, 0);
  bad.fields.erase(bad.fields.begin());
  add("/variety", bad);
  // Frame ids that need escaping in the record ('"', '\\', a control byte, invalid UTF-8).
  test::Cloud2 quoted = test::cloud2_of(synthetic_cloud(700, 7, false), sec++, 444);
  quoted.frame_id = "velo\"dyne\\front\x01\xff";
  add("/variety", quoted);
  add("/variety", test::cloud2_of(PointCloud{}, sec++, 555));  // no points
  add("/variety", test::cloud2_of(synthetic_cloud(10, 8, false), sec++, 666));
  for (int i = 0; i < kSteadyFrames; ++i) {
    // A few points fewer now and then, as a real sensor's clouds vary.
    const uint32_t n = kSteadyPoints - static_cast<uint32_t>(i % 3) * 7;
    add("/steady", test::cloud2_of(synthetic_cloud(n, 100 + i, i % 2 == 0), sec++, 1000u * i));
  }
  // The same, read by --intensity-field signal: the float32 loop (no ring) and the general one.
  for (int i = 0; i < kSteadyFrames; ++i) {
    const uint32_t n = kSteadyPoints - static_cast<uint32_t>(i % 3) * 7;
    add("/named", with_signal(synthetic_cloud(n, 200 + i, false), sec++, i % 2 == 0));
  }
  return out;
}

/// The test bags, written once per process: "ros1-lz4", "ros1-none", "mcap-zstd", "mcap-lz4",
/// "mcap-none", "rosbag2-sqlite" (SQLite's own allocations are malloc's, not counted here).
std::string bag(const std::string& format) {
  static std::map<std::string, std::string> paths;
  if (paths.empty()) {
    const auto ros1 = records(MessageEncoding::ros1);
    paths["ros1-lz4"] = test::cached_ros1_bag("recycling_lz4.bag", ros1, "lz4");
    paths["ros1-none"] = test::cached_ros1_bag("recycling_none.bag", ros1, "none");
    const auto cdr = records(MessageEncoding::cdr);
    paths["mcap-zstd"] = test::write_mcap("recycling_zstd.mcap", cdr, {.compression = "zstd"});
    paths["mcap-lz4"] = test::write_mcap("recycling_lz4.mcap", cdr, {.compression = "lz4"});
    paths["mcap-none"] = test::write_mcap("recycling_none.mcap", cdr, {.compression = ""});
    const std::string db = test::fixture("recycling.db3");
    auto written = test::write_rosbag2_sqlite(db, cdr);
    EXPECT_TRUE(written.ok()) << written.error().message;
    if (written) paths["rosbag2-sqlite"] = db;
  }
  return paths[format];
}

std::unique_ptr<FrameSource> open(const std::string& path, const std::string& topic,
                                  const std::string& intensity_field = {}) {
  SourceOptions options;
  options.bag.topic = topic;
  options.bag.intensity_field = intensity_field;
  auto source = open_frame_source(path, default_frame_setup(), options);
  EXPECT_TRUE(source.ok()) << source.error().message;
  return source ? std::move(source).value() : nullptr;
}

void expect_same_cloud(const PointCloud& a, const PointCloud& b) {
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.ring, b.ring);
  EXPECT_EQ(a.label, b.label);
  EXPECT_EQ(a.has_intensity_field, b.has_intensity_field);
}

void expect_same_frame(const SourceFrame& a, const SourceFrame& b) {
  ASSERT_EQ(a.frame.index(), b.frame.index());
  if (const auto* cloud = std::get_if<PointCloud>(&a.frame))
    expect_same_cloud(*cloud, std::get<PointCloud>(b.frame));
  EXPECT_EQ(a.frame_index, b.frame_index);
  EXPECT_EQ(a.timestamp, b.timestamp);
  EXPECT_EQ(nlohmann::json::parse(a.record_fields), nlohmann::json::parse(b.record_fields))
      << a.record_fields << " vs " << b.record_fields;
  EXPECT_EQ(a.warnings, b.warnings);
}

/// What one read of a source gave: a frame, an error (with last_error), or the end.
struct Step {
  std::optional<SourceFrame> frame;
  std::optional<SourceError> error;
  bool end = false;
};

std::vector<Step> read_with_next(FrameSource& source) {
  std::vector<Step> steps;
  while (true) {
    auto f = source.next();
    if (!f) {
      steps.push_back({std::nullopt, std::nullopt, true});
      return steps;
    }
    if (*f)
      steps.push_back({std::move(*f).value(), std::nullopt, false});
    else
      steps.push_back({std::nullopt, source.last_error(), false});
    if (steps.size() > 1000) return steps;
  }
}

void expect_same_error(const SourceError& a, const SourceError& b) {
  EXPECT_EQ(a.frame_index, b.frame_index);
  EXPECT_EQ(a.error.code, b.error.code);
  EXPECT_EQ(a.error.message, b.error.message);
  EXPECT_EQ(a.fatal, b.fatal);
  EXPECT_EQ(a.record_fields, b.record_fields);
}

/// A SourceFrame that another source filled: every member the bag source must set anew.
SourceFrame used_frame(bool range_image) {
  SourceFrame f;
  if (range_image) {
    RangeImage image;
    image.range.assign(100, 1.0f);
    f.frame = std::move(image);
  } else {
    PointCloud c = synthetic_cloud(7000, 99, true);
    c.label.assign(c.size(), 7u);
    c.has_intensity_field = false;
    f.frame = std::move(c);
  }
  f.frame_index = 1234;
  f.timestamp = 5.0;
  f.record_fields = R"({"sensor": "vlp16", "completeness": 0.5})";
  f.warnings.push_back({"partial_rotation", "a partial rotation"});
  return f;
}

/// Reads `topic` of `path` with next(), then with next_into into one SourceFrame (that first
/// held `start`): the same frames, errors and end; `expected` gets next()'s steps. Intensity
/// from `intensity_field` when it names one.
void expect_next_into_reads_as_next(const std::string& path, const std::string& topic,
                                    std::vector<Step>& expected, SourceFrame start = {},
                                    const std::string& intensity_field = {}) {
  auto by_next = open(path, topic, intensity_field);
  auto by_into = open(path, topic, intensity_field);
  ASSERT_TRUE(by_next && by_into);
  expected = read_with_next(*by_next);
  SourceFrame frame = std::move(start);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE(fmt::format("{} {} step {}", path, topic, i));
    auto got = by_into->next_into(frame);
    const Step& want = expected[i];
    if (want.end) {
      ASSERT_TRUE(got.ok()) << got.error().message;
      EXPECT_FALSE(*got);
    } else if (want.error) {
      ASSERT_FALSE(got.ok());
      ASSERT_TRUE(by_into->last_error().has_value());
      expect_same_error(*by_into->last_error(), *want.error);
      EXPECT_EQ(got.error().message, want.error->error.message);
    } else {
      ASSERT_TRUE(got.ok()) << got.error().message;
      ASSERT_TRUE(*got);
      expect_same_frame(frame, *want.frame);
    }
  }
  // Past the end it stays at the end.
  auto again = by_into->next_into(frame);
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(*again);
}

class BagRecycling : public ::testing::TestWithParam<const char*> {};

TEST_P(BagRecycling, NextIntoReadsTheFramesNextDoesAndNothingLeaksBetweenThem) {
  const std::string path = bag(GetParam());
  ASSERT_FALSE(path.empty());
  std::vector<Step> steps;
  ASSERT_NO_FATAL_FAILURE(expect_next_into_reads_as_next(path, "/variety", steps));
  // The frames are what the bag holds: 8 frames and one error, in order.
  ASSERT_EQ(steps.size(), 10u);
  ASSERT_TRUE(steps[5].error.has_value());
  EXPECT_NE(steps[5].error->error.message.find("no x, y and z fields"), std::string::npos)
      << steps[5].error->error.message;
  auto cloud = [&](std::size_t i) -> const PointCloud& {
    return std::get<PointCloud>(steps[i].frame->frame);
  };
  EXPECT_EQ(cloud(0).size(), 6000u);
  EXPECT_TRUE(cloud(0).has_ring());
  EXPECT_EQ(cloud(1).size(), 1500u);
  EXPECT_FALSE(cloud(1).has_ring());
  EXPECT_EQ(cloud(2).size(), 3000u);
  EXPECT_EQ(cloud(2).intensity, std::vector<float>(3000, 0.0f));  // no intensity field: zeros
  EXPECT_EQ(cloud(3).ring[499], 0);
  EXPECT_EQ(cloud(3).ring[500], 1);
  EXPECT_EQ(cloud(4).ring[31], 31);
  EXPECT_EQ(cloud(4).size(), 2500u);
  EXPECT_EQ(nlohmann::json::parse(steps[6].frame->record_fields)["frame_id"],
            "velo\"dyne\\front\\x01\\xff");
  EXPECT_EQ(cloud(7).size(), 0u);
  EXPECT_FALSE(cloud(7).has_ring());
  EXPECT_EQ(cloud(8).size(), 10u);
  EXPECT_TRUE(steps[9].end);
  EXPECT_EQ(steps[8].frame->frame_index, 8);
}

TEST_P(BagRecycling, AFrameThatHeldAnotherSourcesFrameIsSetAnew) {
  const std::string path = bag(GetParam());
  ASSERT_FALSE(path.empty());
  std::vector<Step> steps;
  ASSERT_NO_FATAL_FAILURE(
      expect_next_into_reads_as_next(path, "/variety", steps, used_frame(false)));
  ASSERT_NO_FATAL_FAILURE(
      expect_next_into_reads_as_next(path, "/variety", steps, used_frame(true)));
}

/// Reads `topic` (kSteadyFrames alike) into one SourceFrame, intensity from `intensity_field`
/// when it names one: the operator new calls of the frames after the first kWarmFrames, on
/// every thread (the prefetch's too).
uint64_t steady_allocations(const std::string& path, const std::string& topic = "/steady",
                            const std::string& intensity_field = {}) {
  auto source = open(path, topic, intensity_field);
  if (!source) return UINT64_MAX;
  SourceFrame frame;
  uint64_t before = 0;
  int frames = 0;
  while (true) {
    if (frames == kWarmFrames) before = bench::allocation_count();
    auto got = source->next_into(frame);
    EXPECT_TRUE(got.ok()) << got.error().message;
    if (!got.ok() || !*got) break;
    ++frames;
  }
  const uint64_t allocations = bench::allocation_count() - before;
  EXPECT_EQ(frames, kSteadyFrames);
  std::printf("%s: %llu allocations in %d steady frames\n", path.c_str(),
              static_cast<unsigned long long>(allocations), frames - kWarmFrames);
  return allocations;
}

TEST_P(BagRecycling, SteadyFramesAllocateNothing) {
  const std::string path = bag(GetParam());
  ASSERT_FALSE(path.empty());
  std::vector<Step> steps;
  ASSERT_NO_FATAL_FAILURE(expect_next_into_reads_as_next(path, "/steady", steps));
  ASSERT_EQ(steps.size(), static_cast<std::size_t>(kSteadyFrames) + 1);
  // With the default prefetch (chunks loaded ahead on worker threads), one chunk ahead on one
  // thread, and none (each chunk loaded when it is taken).
  for (std::optional<ros::PrefetchShape> shape :
       {std::optional<ros::PrefetchShape>(), std::optional<ros::PrefetchShape>({1, 1}),
        std::optional<ros::PrefetchShape>({0, 0})}) {
    ros::set_prefetch_shape(shape);
    SCOPED_TRACE(shape ? fmt::format("prefetch {},{}", shape->depth, shape->threads)
                       : "default prefetch");
    EXPECT_EQ(steady_allocations(path), 0u);
  }
  ros::set_prefetch_shape(std::nullopt);
}

TEST_P(BagRecycling, ANamedIntensityFieldIsReadAndSteadyFramesStillAllocateNothing) {
  const std::string path = bag(GetParam());
  ASSERT_FALSE(path.empty());
  std::vector<Step> steps;
  ASSERT_NO_FATAL_FAILURE(expect_next_into_reads_as_next(path, "/named", steps, {}, "signal"));
  ASSERT_EQ(steps.size(), static_cast<std::size_t>(kSteadyFrames) + 1);
  for (int i : {0, 1}) {
    SCOPED_TRACE(i);
    ASSERT_TRUE(steps[i].frame.has_value());
    const auto& cloud = std::get<PointCloud>(steps[i].frame->frame);
    const PointCloud want = synthetic_cloud(kSteadyPoints - static_cast<uint32_t>(i % 3) * 7,
                                            200 + i, false);
    ASSERT_EQ(cloud.size(), want.size());
    EXPECT_TRUE(cloud.has_intensity_field);
    EXPECT_EQ(cloud.has_ring(), i % 2 == 0);
    for (std::size_t k : {std::size_t{0}, std::size_t{17}, want.size() - 1})
      EXPECT_EQ(cloud.intensity[k], signal_of(want.intensity[k])) << k;
    EXPECT_EQ(nlohmann::json::parse(steps[i].frame->record_fields)["intensity_field"], "signal");
  }
  EXPECT_EQ(steady_allocations(path, "/named", "signal"), 0u);
}

INSTANTIATE_TEST_SUITE_P(Formats, BagRecycling,
                         ::testing::Values("ros1-lz4", "ros1-none", "mcap-zstd", "mcap-lz4",
                                           "mcap-none", "rosbag2-sqlite"),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (char& c : name)
                             if (c == '-') c = '_';
                           return name;
                         });

}  // namespace
}  // namespace lidarq
