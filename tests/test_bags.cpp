// ROS recordings read through open_frame_source: PointCloud2 of any layout in both
// serializations, ROS 1 bags written by python3-rosbag, MCAP and rosbag2 SQLite written by the
// spec-following writers of support/ros_writers, bad input of each kind, and `lidarq info`.

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <variant>

#include <fmt/format.h>

#include "io/ros/pointcloud2.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/scorer.hpp"
#include "support/bag_fixtures.hpp"
#include "support/ros_writers.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using ros::MessageEncoding;
using test::Frames;
using test::records_of;
using test::ros1_fixture;
using test::stamp_of;
using test::test_frames;
using test::two_cloud_topics_mcap;
using test::write_mcap;

template <class T>
void put(std::string& out, T v, bool big = false) {
  char b[sizeof v];
  std::memcpy(b, &v, sizeof v);
  if (big) std::reverse(b, b + sizeof v);
  out.append(b, sizeof v);
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// `m` serialized, parsed and decoded, its intensity from `intensity_field` when it names one.
Result<PointCloud> decode(const test::Cloud2& m, MessageEncoding e,
                          const std::string& intensity_field = {}) {
  const std::string bytes = e == MessageEncoding::cdr ? test::serialize_cdr(m) : test::serialize_ros1(m);
  auto msg = ros::parse_pointcloud2(bytes, e);
  if (!msg) return msg.error();
  return ros::decode_pointcloud2(*msg, intensity_field);
}

constexpr MessageEncoding kEncodings[] = {MessageEncoding::ros1, MessageEncoding::cdr};

/// A value each PointField datatype (1..8: INT8 .. FLOAT64) holds exactly, by datatype - 1.
constexpr double kDatatypeValues[] = {-7, 200, -3000, 60000, -100000, 4000000, 1.5, -2.25};

/// Appends `v` as PointField datatype `datatype` (1..8), byte-swapped when `big`.
void put_as(std::string& out, uint8_t datatype, double v, bool big) {
  switch (datatype) {
    case 1: put<int8_t>(out, static_cast<int8_t>(v), big); break;
    case 2: put<uint8_t>(out, static_cast<uint8_t>(v), big); break;
    case 3: put<int16_t>(out, static_cast<int16_t>(v), big); break;
    case 4: put<uint16_t>(out, static_cast<uint16_t>(v), big); break;
    case 5: put<int32_t>(out, static_cast<int32_t>(v), big); break;
    case 6: put<uint32_t>(out, static_cast<uint32_t>(v), big); break;
    case 7: put<float>(out, static_cast<float>(v), big); break;
    case 8: put<double>(out, v, big); break;
  }
}

// ---------------------------------------------------------------- PointCloud2 decoding

TEST(PointCloud2, EveryDatatypeInEitherByteOrderWithPadding) {
  // x of each of the eight datatypes; y, z float32; the points padded to 24 bytes.
  const uint8_t types[] = {1, 2, 3, 4, 5, 6, 7, 8};
  for (bool big : {false, true}) {
    for (int t = 0; t < 8; ++t) {
      test::Cloud2 m;
      m.width = 2;
      m.point_step = 24;
      m.row_step = 48;
      m.is_bigendian = big;
      m.fields = {{"y", 0, 7, 1}, {"z", 4, 7, 1}, {"x", 8, types[t], 1}};
      for (int p = 0; p < 2; ++p) {
        std::string point;
        put<float>(point, 1.0f + p, big);
        put<float>(point, -0.5f, big);
        put_as(point, types[t], kDatatypeValues[t], big);
        point.resize(24, '\x5a');
        m.data += point;
      }
      for (auto e : kEncodings) {
        auto cloud = decode(m, e);
        ASSERT_TRUE(cloud.ok()) << cloud.error().message;
        ASSERT_EQ(cloud->size(), 2u);
        EXPECT_EQ(cloud->x[1], static_cast<float>(kDatatypeValues[t])) << "datatype " << int(types[t]);
        EXPECT_EQ(cloud->y[1], 2.0f);
        EXPECT_EQ(cloud->z[0], -0.5f);
        EXPECT_EQ(cloud->intensity[0], 0.0f) << "no intensity field: 0";
        // and said, as the PCD and PLY readers say it: the multiplier's check names it.
        EXPECT_FALSE(cloud->has_intensity_field);
        EXPECT_FALSE(cloud->has_ring());
      }
    }
  }
}

TEST(PointCloud2, OrganizedCloudGivesRowsAsRingsAndSkipsRowPadding) {
  test::Cloud2 m;
  m.height = 3;
  m.width = 2;
  m.point_step = 16;
  m.row_step = 40;  // 8 bytes of padding after each row
  m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"reflectivity", 12, 4, 1}};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 2; ++c) {
      put<float>(m.data, 10.0f * r + c);
      put<float>(m.data, 0.0f);
      put<float>(m.data, 1.0f);
      put<uint16_t>(m.data, static_cast<uint16_t>(100 * r + c));
      put<uint16_t>(m.data, 0);
    }
    m.data.append(8, '\x7f');
  }
  for (auto e : kEncodings) {
    auto cloud = decode(m, e);
    ASSERT_TRUE(cloud.ok()) << cloud.error().message;
    ASSERT_EQ(cloud->size(), 6u);
    ASSERT_TRUE(cloud->has_ring());
    EXPECT_EQ(cloud->x[5], 21.0f);
    EXPECT_EQ(cloud->intensity[3], 101.0f) << "reflectivity is the intensity";
    EXPECT_TRUE(cloud->has_intensity_field);
    EXPECT_EQ(cloud->ring[0], 0);
    EXPECT_EQ(cloud->ring[3], 1);
    EXPECT_EQ(cloud->ring[5], 2);
  }
}

TEST(PointCloud2, NoPointsIsAnEmptyCloudWhateverTheHeight) {
  // Width 0 under the largest height: an empty cloud at once, in either decoder (a float32
  // layout and one with a ring field), not four billion empty rows walked.
  for (bool with_ring : {false, true}) {
    test::Cloud2 m;
    m.height = std::numeric_limits<uint32_t>::max();
    m.width = 0;
    m.point_step = with_ring ? 18 : 16;
    m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"intensity", 12, 7, 1}};
    if (with_ring) m.fields.push_back({"ring", 16, 4, 1});
    for (auto e : kEncodings) {
      auto cloud = decode(m, e);
      ASSERT_TRUE(cloud.ok()) << cloud.error().message;
      EXPECT_EQ(cloud->size(), 0u);
    }
  }
}

TEST(PointCloud2, Float32LayoutReadsAsTheGenericDecoderDoes) {
  // float32 x y z intensity in host order is read by plain loads; the same points with a
  // float64 x (so the general decoder) must give the same cloud, organized rows as rings.
  auto make = [](bool f64) {
    test::Cloud2 m;
    m.height = 2;
    m.width = 3;
    m.point_step = 32;
    m.row_step = 3 * 32 + 4;
    m.fields = {{"x", 16, static_cast<uint8_t>(f64 ? 8 : 7)}, {"y", 4, 7}, {"z", 8, 7}, {"intensity", 0, 7}};
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) {
        std::string p;
        put<float>(p, 0.25f * (r * 3 + c));  // intensity
        put<float>(p, -1.5f * c);
        put<float>(p, 2.0f + r);
        put<float>(p, 0.0f);
        if (f64) put<double>(p, 10.5 + r * 3 + c);
        else put<float>(p, 10.5f + r * 3 + c);
        p.resize(32, '\x11');
        m.data += p;
      }
      m.data.append(4, '\x22');
    }
    return m;
  };
  for (auto e : kEncodings) {
    auto fast = decode(make(false), e), general = decode(make(true), e);
    ASSERT_TRUE(fast.ok() && general.ok());
    EXPECT_EQ(fast->x, general->x);
    EXPECT_EQ(fast->y, general->y);
    EXPECT_EQ(fast->z, general->z);
    EXPECT_EQ(fast->intensity, general->intensity);
    EXPECT_EQ(fast->ring, general->ring);
    EXPECT_EQ(fast->x[4], 14.5f);
    EXPECT_EQ(fast->intensity[5], 1.25f);
    EXPECT_EQ(fast->ring, (std::vector<uint16_t>{0, 0, 0, 1, 1, 1}));
  }
}

TEST(PointCloud2, FieldNamesOfRealDrivers) {
  // Ouster: intensity and reflectivity both (intensity wins), ring uint16; Hesai/others:
  // `i` and `laser_id`/`channel` of small integer types.
  struct Case {
    std::vector<test::Cloud2::Field> fields;
    float intensity;
    uint16_t ring;
  };
  const std::vector<Case> cases = {
      {{{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"reflectivity", 12, 2}, {"intensity", 13, 2}, {"ring", 14, 4}}, 9, 0x0807},
      {{{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"i", 13, 2}, {"laser_id", 12, 2}}, 9, 8},
      {{{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"intensity", 13, 2}, {"channel", 14, 4}}, 9, 0x0807},
  };
  for (const auto& c : cases) {
    test::Cloud2 m;
    m.width = 1;
    m.point_step = 16;
    m.row_step = 16;
    m.fields = c.fields;
    put<float>(m.data, 1.f);
    put<float>(m.data, 2.f);
    put<float>(m.data, 3.f);
    m.data += std::string("\x08\x09\x07\x08", 4);
    for (auto e : kEncodings) {
      auto cloud = decode(m, e);
      ASSERT_TRUE(cloud.ok()) << cloud.error().message;
      EXPECT_EQ(cloud->intensity[0], c.intensity);
      ASSERT_TRUE(cloud->has_ring());
      EXPECT_EQ(cloud->ring[0], c.ring);
    }
  }
}

TEST(PointCloud2, IntensityFieldPicksANamedFieldOfAnyDatatype) {
  // Ouster-like: float32 intensity, uint16 reflectivity, and a custom `signal` of each of the
  // eight datatypes; --intensity-field reads the one it names, whatever the byte order.
  for (bool big : {false, true}) {
    for (uint8_t t = 1; t <= 8; ++t) {
      test::Cloud2 m;
      m.width = 2;
      m.point_step = 32;
      m.row_step = 64;
      m.is_bigendian = big;
      m.fields = {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"intensity", 12, 7},
                  {"reflectivity", 16, 4}, {"signal", 18, t}};
      for (int p = 0; p < 2; ++p) {
        std::string point;
        for (float v : {1.0f + p, 2.0f, 3.0f, 0.5f + p}) put<float>(point, v, big);
        put<uint16_t>(point, static_cast<uint16_t>(300 + p), big);
        put_as(point, t, kDatatypeValues[t - 1], big);
        point.resize(32, '\x5a');
        m.data += point;
      }
      for (auto e : kEncodings) {
        SCOPED_TRACE(fmt::format("datatype {} big-endian {}", t, big));
        auto by_default = decode(m, e), reflectivity = decode(m, e, "reflectivity"),
             signal = decode(m, e, "signal");
        ASSERT_TRUE(by_default.ok() && reflectivity.ok() && signal.ok());
        EXPECT_EQ(by_default->intensity, (std::vector<float>{0.5f, 1.5f}));
        EXPECT_EQ(reflectivity->intensity, (std::vector<float>{300.0f, 301.0f}));
        EXPECT_EQ(signal->intensity[1], static_cast<float>(kDatatypeValues[t - 1]));
        for (const auto* c : {&*by_default, &*reflectivity, &*signal}) {
          EXPECT_TRUE(c->has_intensity_field);
          EXPECT_EQ(c->x, (std::vector<float>{1.0f, 2.0f}));
        }
      }
    }
  }
  // The float32 layout's own loop (no ring, host order), with a field the default names miss.
  test::Cloud2 m;
  m.width = 1;
  m.point_step = 16;
  m.row_step = 16;
  m.fields = {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"signal", 12, 7}};
  for (float v : {1.0f, 2.0f, 3.0f, 42.5f}) put<float>(m.data, v);
  for (auto e : kEncodings) {
    auto by_default = decode(m, e), named = decode(m, e, "signal");
    ASSERT_TRUE(by_default.ok() && named.ok());
    EXPECT_FALSE(by_default->has_intensity_field);
    EXPECT_EQ(by_default->intensity[0], 0.0f);
    EXPECT_TRUE(named->has_intensity_field);
    EXPECT_EQ(named->intensity[0], 42.5f);
  }
}

TEST(PointCloud2, AMissingOrTakenIntensityFieldIsAnErrorListingTheFields) {
  test::Cloud2 m;
  m.width = 1;
  m.point_step = 18;
  m.row_step = 18;
  m.fields = {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"intensity", 12, 7}, {"ring", 16, 4}};
  m.data.assign(18, '\0');
  const std::pair<std::string, std::string> cases[] = {
      {"signal", "no field 'signal' (--intensity-field); the fields are x, y, z, intensity, ring"},
      // The exact name: the message's own, as every PointCloud2 field is matched.
      {"Intensity", "no field 'Intensity' (--intensity-field)"},
      {"x", "field 'x' is read as x, so it cannot be the intensity (--intensity-field); the "
            "fields are x, y, z, intensity, ring"},
      {"ring", "field 'ring' is read as the ring, so it cannot be the intensity"},
  };
  for (const auto& [field, says] : cases) {
    for (auto e : kEncodings) {
      auto cloud = decode(m, e, field);
      ASSERT_FALSE(cloud.ok()) << field;
      EXPECT_NE(cloud.error().message.find(says), std::string::npos) << cloud.error().message;
      EXPECT_EQ(cloud.error().message.find('\n'), std::string::npos);
    }
  }
  // A field name that is not printable text is quoted in the message.
  m.fields[3].name = "inten\nsity";
  auto cloud = decode(m, MessageEncoding::ros1, "signal");
  ASSERT_FALSE(cloud.ok());
  EXPECT_NE(cloud.error().message.find("the fields are x, y, z, inten\\x0asity, ring"),
            std::string::npos)
      << cloud.error().message;
}

TEST(PointCloud2, BadLayoutsAreOneLineErrorsSayingWhat) {
  auto base = [] {
    test::Cloud2 m;
    m.width = 2;
    m.point_step = 12;
    m.row_step = 24;
    m.fields = {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}};
    m.data.assign(24, '\0');
    return m;
  };
  struct Case {
    test::Cloud2 m;
    std::string says;
  };
  std::vector<Case> cases;
  cases.push_back({base(), ""});
  cases.back().m.data.resize(23);
  cases.back().says = "shorter than row_step 24 x height 1";
  cases.push_back({base(), "passes point_step 12"});
  cases.back().m.fields[2].offset = 9;
  cases.push_back({base(), "unknown datatype 9"});
  cases.back().m.fields[1].datatype = 9;
  cases.push_back({base(), "no x, y and z"});
  cases.back().m.fields.pop_back();
  for (const auto& c : cases) {
    for (auto e : kEncodings) {
      auto cloud = decode(c.m, e);
      ASSERT_FALSE(cloud.ok()) << c.says;
      EXPECT_NE(cloud.error().message.find(c.says), std::string::npos) << cloud.error().message;
      EXPECT_EQ(cloud.error().message.find('\n'), std::string::npos);
    }
  }
  // A message cut short is an error of its own, in either serialization.
  for (auto e : kEncodings) {
    test::Cloud2 m = base();
    std::string bytes = e == MessageEncoding::cdr ? test::serialize_cdr(m) : test::serialize_ros1(m);
    for (std::size_t n = 0; n < bytes.size(); n += 7)
      EXPECT_FALSE(ros::parse_pointcloud2(std::string_view(bytes).substr(0, n), e).ok()) << n;
  }
}

TEST(PointCloud2, CdrBytesAreTheSpecLayout) {
  // DDS-XTypes CDR v1, little-endian: encapsulation 00 01 00 00; int32 sec, uint32 nanosec;
  // string = uint32 length counting the NUL, bytes, NUL; then each value aligned to its size
  // counted from after the encapsulation header.
  test::Cloud2 m;
  m.sec = 5;
  m.nsec = 6;
  m.frame_id = "ab";
  m.height = 1;
  m.width = 1;
  m.fields = {{"x", 0, 7, 1}};
  m.point_step = 4;
  m.row_step = 4;
  m.data = std::string("\x01\x02\x03\x04", 4);
  const char kWant[] =
      "\x00\x01\x00\x00"           // CDR_LE
      "\x05\x00\x00\x00"           // sec
      "\x06\x00\x00\x00"           // nanosec
      "\x03\x00\x00\x00" "ab\0"    // frame_id
      "\x00"                       // pad to 4
      "\x01\x00\x00\x00"           // height
      "\x01\x00\x00\x00"           // width
      "\x01\x00\x00\x00"           // 1 field
      "\x02\x00\x00\x00" "x\0"     // name
      "\x00\x00"                   // pad to 4
      "\x00\x00\x00\x00"           // offset
      "\x07"                       // datatype FLOAT32
      "\x00\x00\x00"               // pad to 4
      "\x01\x00\x00\x00"           // count
      "\x00"                       // is_bigendian
      "\x00\x00\x00"               // pad to 4
      "\x04\x00\x00\x00"           // point_step
      "\x04\x00\x00\x00"           // row_step
      "\x04\x00\x00\x00" "\x01\x02\x03\x04"  // data
      "\x01";                      // is_dense
  const std::string want(kWant, sizeof kWant - 1);
  EXPECT_EQ(test::serialize_cdr(m), want);
  auto msg = ros::parse_pointcloud2(want, MessageEncoding::cdr);
  ASSERT_TRUE(msg.ok()) << msg.error().message;
  EXPECT_EQ(msg->frame_id, "ab");
  EXPECT_EQ(msg->stamp_ns(), 5000000006);
  EXPECT_EQ(msg->data, std::string_view("\x01\x02\x03\x04", 4));
}

TEST(Mcap, RecordBytesAreTheSpecLayout) {
  // mcap.dev/spec: opcode uint8, length uint64, then the fields; strings uint32 length + bytes.
  EXPECT_EQ(test::McapWriter::header_record("ros2", "x"),
            std::string("\x01" "\x0d\x00\x00\x00\x00\x00\x00\x00"
                        "\x04\x00\x00\x00" "ros2" "\x01\x00\x00\x00" "x", 22));
  EXPECT_EQ(test::McapWriter::message_record(3, 9, 0x0102030405060708ull, 1, "hi"),
            std::string("\x05" "\x18\x00\x00\x00\x00\x00\x00\x00"
                        "\x03\x00" "\x09\x00\x00\x00"
                        "\x08\x07\x06\x05\x04\x03\x02\x01"
                        "\x01\x00\x00\x00\x00\x00\x00\x00" "hi", 33));
  test::McapWriter w({.chunked = false, .compression = "", .summary = false});
  const std::string file = w.finish();
  EXPECT_EQ(file.substr(0, 8), std::string("\x89MCAP0\r\n", 8));
  EXPECT_EQ(file.substr(file.size() - 8), std::string("\x89MCAP0\r\n", 8));
  // Footer: opcode 0x02, length 20, summary_start 0 (no summary), summary_offset_start, crc.
  EXPECT_EQ(file.substr(file.size() - 37, 9), std::string("\x02\x14\0\0\0\0\0\0\0", 9));
}

// ---------------------------------------------------------------- real frames in bags

FrameScore score_of(const PointCloud& cloud, Scorer& scorer) {
  auto image = frame_image(cloud, default_frame_setup());
  EXPECT_TRUE(image.ok());
  auto score = scorer.score(image->image, default_frame_setup().metric);
  EXPECT_TRUE(score.ok());
  return score.ok() ? *score : FrameScore{};
}

/// Reads every frame of the bag and checks each against its .bin: the same points, the same
/// score, the header stamp, topic and frame_id in the record (and the intensity field, where
/// the options or the setup name one).
void expect_frames_are_the_bins(const std::string& path, const std::string& kind,
                                std::size_t n = 3, const SourceOptions& options = {},
                                const FrameSetup& setup = default_frame_setup()) {
  SCOPED_TRACE(path);
  const Frames& f = test_frames();
  const std::string& named =
      options.bag.intensity_field.empty() ? setup.intensity_field : options.bag.intensity_field;
  const std::string field_member =
      named.empty() ? "" : fmt::format(R"(, "intensity_field": "{}")", named);
  auto source = open_frame_source(path, setup, options);
  ASSERT_TRUE(source.ok()) << source.error().message;
  EXPECT_EQ((*source)->kind(), kind);
  auto scorer = make_scorer(Backend::cpu);
  ASSERT_TRUE(scorer.ok());
  std::size_t i = 0;
  while (auto frame = (*source)->next()) {
    ASSERT_TRUE(frame->ok()) << frame->error().message;
    ASSERT_LT(i, n);
    const auto& got = std::get<PointCloud>((*frame)->frame);
    const auto& want = f.clouds[i];
    EXPECT_EQ((*frame)->frame_index, static_cast<int64_t>(i));
    ASSERT_EQ(got.size(), want.size());
    EXPECT_EQ(got.x, want.x);
    EXPECT_EQ(got.z, want.z);
    EXPECT_EQ(got.intensity, want.intensity);
    EXPECT_EQ(got.ring, want.ring);
    static std::map<std::size_t, FrameScore> bin_scores;  // the .bins are scored once
    if (!bin_scores.count(i)) bin_scores[i] = score_of(want, **scorer);
    const FrameScore a = score_of(got, **scorer), &b = bin_scores[i];
    ASSERT_TRUE(a.score.has_value());
    EXPECT_EQ(a.score, b.score);
    EXPECT_EQ(a.moran.size(), b.moran.size());
    ASSERT_TRUE((*frame)->timestamp.has_value());
    EXPECT_NEAR(*(*frame)->timestamp, stamp_of(static_cast<int>(i)) * 1e-9, 1e-6);
    EXPECT_EQ((*frame)->record_fields,
              fmt::format(R"({{"topic": "/points", "frame_id": "velodyne"{}, "stamp_ns": {}}})",
                          field_member, stamp_of(static_cast<int>(i))));
    ++i;
  }
  EXPECT_EQ(i, n);
  EXPECT_FALSE((*source)->last_error().has_value());
}

TEST(Mcap, FramesScoreAsTheirBinsWithAndWithoutSummaryAndChunks) {
  LIDARQ_REQUIRE_DATA();
  const auto records = records_of(test_frames(), MessageEncoding::cdr);
  expect_frames_are_the_bins(write_mcap("zstd.mcap", records, {}), "mcap");
  expect_frames_are_the_bins(
      write_mcap("lz4.mcap", records, {.compression = "lz4", .summary = false, .messages_per_chunk = 3}),
      "mcap");
  const std::string plain = write_mcap("plain.mcap", records, {.chunked = false, .compression = "", .summary = false});
  expect_frames_are_the_bins(plain, "mcap");

  auto source = open_frame_source(test::fixture("zstd.mcap"), default_frame_setup());
  ASSERT_TRUE(source.ok());
  auto summary = (*source)->summary_json();
  ASSERT_TRUE(summary.ok());
  EXPECT_NE(summary->find(R"("summary": true, "chunks": 3, "compression": ["zstd"])"), std::string::npos) << *summary;
  EXPECT_NE(summary->find(R"({"topic": "/points", "type": "sensor_msgs/msg/PointCloud2", "messages": 3, "start_ns": 1317000000123456789, "end_ns": 1317000000323456790})"),
            std::string::npos) << *summary;
  EXPECT_NE(summary->find(R"("messages": 6)"), std::string::npos) << *summary;
  auto scanned = open_frame_source(plain, default_frame_setup());
  ASSERT_TRUE(scanned.ok());
  EXPECT_NE((*scanned)->summary_json()->find(R"("topic": "/chatter", "type": "std_msgs/msg/String", "messages": 3)"),
            std::string::npos) << "a file without a summary is scanned for its counts";
}

TEST(Mcap, BadChunkIsAnErrorNamingFileTopicAndIndexAndTheOthersAreRead) {
  LIDARQ_REQUIRE_DATA();
  const auto records = records_of(test_frames(), MessageEncoding::cdr);
  // Uncompressed chunks of one frame each: flip a byte of the second chunk's points, so only
  // its CRC says so.
  std::string path = write_mcap("badcrc.mcap", records, {.compression = "", .messages_per_chunk = 2});
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::size_t second = bytes.find(std::string("\x06", 1), bytes.size() / 3);
  ASSERT_NE(second, std::string::npos);
  bytes[second + 4000] ^= 0x40;
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;

  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok()) << source.error().message;
  int frames = 0, errors = 0;
  while (auto frame = (*source)->next()) {
    if (frame->ok()) {
      ++frames;
      continue;
    }
    ++errors;
    const std::string& msg = frame->error().message;
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("topic /points: message 1: chunk at byte"), std::string::npos) << msg;
    EXPECT_NE(msg.find("CRC"), std::string::npos) << msg;
    ASSERT_TRUE((*source)->last_error().has_value());
    EXPECT_FALSE((*source)->last_error()->fatal);
  }
  EXPECT_EQ(errors, 1);
  EXPECT_EQ(frames, 2) << "the frames before and after the bad chunk are read";
}

TEST(Mcap, SummaryThatFailsItsCrcIsNotTrustedAndTheFileIsScanned) {
  LIDARQ_REQUIRE_DATA();
  std::string path = write_mcap("badsummary.mcap", records_of(test_frames(), MessageEncoding::cdr), {});
  std::string bytes = read_bytes(path);
  // The Statistics record's message_count: the summary's CRC no longer holds.
  // (opcode 0x0b, length 66: 46 bytes of fields and two channels' counts).
  const std::size_t stats = bytes.rfind(std::string("\x0b\x42\0\0\0\0\0\0\0", 9));
  ASSERT_NE(stats, std::string::npos);
  bytes[stats + 9] ^= 0x7f;
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok()) << source.error().message;
  auto summary = (*source)->summary_json();
  EXPECT_NE(summary->find(R"("summary": false, "summary_crc_mismatch": true)"), std::string::npos) << *summary;
  EXPECT_NE(summary->find(R"("messages": 6)"), std::string::npos) << "counts from the scan: " << *summary;
  expect_frames_are_the_bins(path, "mcap");
}

TEST(Mcap, TruncatedFileReadsTheMessagesBeforeTheCutAndSaysWhereItStopped) {
  LIDARQ_REQUIRE_DATA();
  const auto records = records_of(test_frames(), MessageEncoding::cdr, 2);
  std::string path = write_mcap("cut.mcap", records, {.chunked = false, .compression = "", .summary = false});
  fs::resize_file(path, fs::file_size(path) * 3 / 4);
  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok()) << source.error().message;
  auto first = (*source)->next();
  ASSERT_TRUE(first && first->ok());
  auto second = (*source)->next();
  ASSERT_TRUE(second && !second->ok());
  EXPECT_NE(second->error().message.find("topic /points: message 1: record at byte"), std::string::npos)
      << second->error().message;
  EXPECT_NE(second->error().message.find("truncated"), std::string::npos);
  ASSERT_TRUE((*source)->last_error()->fatal);
  EXPECT_NE((*source)->last_error()->record_fields.find("\"stopped_at_byte\": "), std::string::npos);
  EXPECT_FALSE((*source)->next().has_value());
}

TEST(Mcap, SeveralCloudTopicsNeedTopicAndTheErrorListsThem) {
  LIDARQ_REQUIRE_DATA();
  const std::string path = two_cloud_topics_mcap("two.mcap");
  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_FALSE(source.ok());
  EXPECT_NE(source.error().message.find(
                "2 PointCloud2 topics, pick one with --topic: /points (sensor_msgs/msg/PointCloud2, 2 "
                "messages), /points_front (sensor_msgs/msg/PointCloud2, 1 messages)"),
            std::string::npos)
      << source.error().message;
  SourceOptions o;
  o.bag.topic = "/points_front";
  auto picked = open_frame_source(path, default_frame_setup(), o);
  ASSERT_TRUE(picked.ok()) << picked.error().message;
  auto f = (*picked)->next();
  ASSERT_TRUE(f && f->ok());
  EXPECT_NE((*f)->record_fields.find("/points_front"), std::string::npos);
  EXPECT_FALSE((*picked)->next().has_value());
  o.bag.topic = "/chatter";
  auto wrong = open_frame_source(path, default_frame_setup(), o);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().message.find("topic /chatter is std_msgs/msg/String"), std::string::npos);
}

TEST(Rosbag2Sqlite, FramesScoreAsTheirBinsFromTheFolderAndTheDb3) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = fs::path(test::temp_dir()) / "rosbag2_run";
  fs::create_directories(dir);
  const std::string db = (dir / "run_0.db3").string();
  ASSERT_TRUE(test::write_rosbag2_sqlite(db, records_of(test_frames(), MessageEncoding::cdr)).ok());
  expect_frames_are_the_bins(dir.string(), "rosbag2-sqlite");
  expect_frames_are_the_bins(db, "rosbag2-sqlite");
  auto source = open_frame_source(db, default_frame_setup());
  ASSERT_TRUE(source.ok());
  EXPECT_NE((*source)->summary_json()->find(
                R"({"topic": "/points", "type": "sensor_msgs/msg/PointCloud2", "messages": 3, "start_ns": 1317000000123456789, "end_ns": 1317000000323456789})"),
            std::string::npos)
      << *(*source)->summary_json();
}


class Ros1Compression : public ::testing::TestWithParam<const char*> {};

TEST_P(Ros1Compression, FramesScoreAsTheirBins) {
  LIDARQ_REQUIRE_DATA();
  const std::string compression = GetParam();
  const std::string path = ros1_fixture(compression);
  ASSERT_FALSE(path.empty());
  expect_frames_are_the_bins(path, "ros1-bag");
  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok());
  auto summary = (*source)->summary_json();
  EXPECT_NE(summary->find(fmt::format(R"("indexed": true, "chunks": 4, "compression": ["{}"])", compression)),
            std::string::npos) << *summary;
  EXPECT_NE(summary->find(R"({"topic": "/points", "type": "sensor_msgs/PointCloud2", "messages": 3)"),
            std::string::npos) << *summary;
}

INSTANTIATE_TEST_SUITE_P(Ros1Bag, Ros1Compression, ::testing::Values("none", "bz2", "lz4"));

// ---------------------------------------------------------------- --intensity-field

/// The test frames with their intensities in a float32 `signal` field (records_with_field), in
/// every container: kind -> path.
std::map<std::string, std::string> signal_bags() {
  std::map<std::string, std::string> out;
  const auto cdr = test::records_with_field(test_frames(), MessageEncoding::cdr, "signal");
  out["mcap"] = write_mcap("signal.mcap", cdr, {});
  const std::string db = test::fixture("signal.db3");
  if (test::write_rosbag2_sqlite(db, cdr)) out["rosbag2-sqlite"] = db;
  out["ros1-bag"] = test::cached_ros1_bag(
      "signal.bag", test::records_with_field(test_frames(), MessageEncoding::ros1, "signal"),
      "lz4");
  return out;
}

/// A setup whose intensity field is `field` (as --intensity-field or a config sets it).
FrameSetup setup_with_field(const std::string& field) {
  SetupRequest request;
  request.flags.intensity_field = field;
  auto setup = make_frame_setup(request);
  EXPECT_TRUE(setup.ok()) << setup.error().message;
  return setup ? std::move(setup).value() : FrameSetup{};
}

TEST(BagIntensityField, ANamedFieldIsTheIntensityInEveryContainer) {
  LIDARQ_REQUIRE_DATA();
  for (const auto& [kind, path] : signal_bags()) {
    SCOPED_TRACE(kind);
    ASSERT_FALSE(path.empty());
    // Named in the bag options, or in the setup (--intensity-field, a config): the frames are
    // their files, and each record says which field it read.
    SourceOptions options;
    options.bag.intensity_field = "signal";
    expect_frames_are_the_bins(path, kind, 3, options);
    expect_frames_are_the_bins(path, kind, 3, {}, setup_with_field("signal"));
    // Unnamed, the default names find `intensity`, which holds other values, as before.
    auto source = open_frame_source(path, default_frame_setup());
    ASSERT_TRUE(source.ok()) << source.error().message;
    for (std::size_t i = 0; i < 3; ++i) {
      auto frame = (*source)->next();
      ASSERT_TRUE(frame && frame->ok());
      const auto& got = std::get<PointCloud>((*frame)->frame);
      const auto& want = test_frames().clouds[i];
      ASSERT_EQ(got.size(), want.size());
      EXPECT_EQ(got.intensity[7], want.intensity[7] * 0.5f + 1.0f);
      EXPECT_EQ((*frame)->record_fields.find("intensity_field"), std::string::npos);
    }
  }
}

TEST(BagIntensityField, AMissingNamedFieldFailsEachFrameNamingFileTopicMessageAndFields) {
  LIDARQ_REQUIRE_DATA();
  const std::string path =
      write_mcap("no_signal.mcap", records_of(test_frames(), MessageEncoding::cdr), {});
  const std::string ros1 = ros1_fixture("lz4");
  ASSERT_FALSE(ros1.empty());
  for (const std::string& file : {path, ros1}) {
    SCOPED_TRACE(file);
    auto source = open_frame_source(file, setup_with_field("signal"));
    ASSERT_TRUE(source.ok()) << source.error().message;
    int errors = 0;
    while (auto frame = (*source)->next()) {
      ASSERT_FALSE(frame->ok()) << "frame " << errors << " has no signal field";
      const std::string& message = frame->error().message;
      const std::string fields = test_frames().clouds[errors].has_ring()
                                     ? "x, y, z, intensity, ring"
                                     : "x, y, z, intensity";
      EXPECT_EQ(message, fmt::format("{}: topic /points: message {}: no field 'signal' "
                                     "(--intensity-field); the fields are {}",
                                     file, errors, fields));
      ASSERT_TRUE((*source)->last_error().has_value());
      EXPECT_FALSE((*source)->last_error()->fatal) << "the next message is still read";
      EXPECT_EQ((*source)->last_error()->frame_index, errors);
      ++errors;
    }
    EXPECT_EQ(errors, 3);
  }
}

/// The bag as a recorder leaves it when killed: index_pos 0 in the bag header and no index
/// section; "" when `path` has no index_pos.
std::string unindexed_copy(const std::string& path, const std::string& name) {
  std::string bytes = read_bytes(path);
  const std::size_t at = bytes.find("index_pos=");
  if (at == std::string::npos) return {};
  uint64_t index_pos = 0;
  std::memcpy(&index_pos, bytes.data() + at + 10, 8);
  std::memset(bytes.data() + at + 10, 0, 8);
  bytes.resize(index_pos);
  const std::string out = test::fixture(name);
  std::ofstream(out, std::ios::binary) << bytes;
  return out;
}

TEST(Ros1Bag, UnindexedBagIsScanned) {
  LIDARQ_REQUIRE_DATA();
  const std::string path = ros1_fixture("lz4");
  ASSERT_FALSE(path.empty());
  const std::string open_bag = unindexed_copy(path, "unindexed.bag");
  ASSERT_FALSE(open_bag.empty());
  expect_frames_are_the_bins(open_bag, "ros1-bag");
  auto source = open_frame_source(open_bag, default_frame_setup());
  ASSERT_TRUE(source.ok());
  EXPECT_NE((*source)->summary_json()->find(R"("indexed": false)"), std::string::npos);
  EXPECT_NE((*source)->summary_json()->find(R"("/chatter", "type": "std_msgs/String", "messages": 3)"),
            std::string::npos) << *(*source)->summary_json();
}

TEST(Ros1Bag, ChunkThatDoesNotDecompressIsAnErrorAndTheOthersAreRead) {
  LIDARQ_REQUIRE_DATA();
  const std::string good = ros1_fixture("bz2");
  ASSERT_FALSE(good.empty());
  const std::string path = test::fixture("bad_bz2.bag");
  std::string bytes = read_bytes(good);
  // The second chunk's compressed bytes spoilt: that message is an error, the others read.
  std::size_t chunk = bytes.find("compression=bz2");
  chunk = bytes.find("compression=bz2", chunk + 1);
  ASSERT_NE(chunk, std::string::npos);
  for (int k = 0; k < 64; ++k) bytes[chunk + 200 + k] = static_cast<char>(k * 37);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  {
    auto source = open_frame_source(path, default_frame_setup());
    ASSERT_TRUE(source.ok()) << source.error().message;
    std::vector<std::string> seen;
    while (auto f = (*source)->next())
      seen.push_back(f->ok() ? std::to_string((*f)->frame_index) : f->error().message);
    ASSERT_EQ(seen.size(), 3u);
    EXPECT_EQ(seen[0], "0");
    EXPECT_NE(seen[1].find("topic /points: message 1: chunk at byte"), std::string::npos) << seen[1];
    EXPECT_NE(seen[1].find("bz2 chunk does not decompress"), std::string::npos) << seen[1];
    EXPECT_EQ(seen[2], "1") << "the frame after the lost chunk is read";
  }
}

TEST(Ros1Bag, TruncatedBagReadsTheMessagesBeforeTheCutAndSaysWhereItStopped) {
  LIDARQ_REQUIRE_DATA();
  const std::string good = ros1_fixture("none");
  ASSERT_FALSE(good.empty());
  // Cut inside the third chunk (an unindexed bag then: its index is gone).
  std::string bytes = read_bytes(good);
  std::size_t third = 0;
  for (int k = 0; k < 3; ++k) third = bytes.find("compression=none", third + 1);
  ASSERT_NE(third, std::string::npos);
  bytes.resize(third + 1000);
  const std::string cut = test::fixture("cut.bag");
  std::ofstream(cut, std::ios::binary) << bytes;
  auto source = open_frame_source(cut, default_frame_setup());
  ASSERT_TRUE(source.ok()) << source.error().message;
  int frames = 0;
  std::optional<std::string> stopped;
  while (auto f = (*source)->next()) {
    if (f->ok()) ++frames;
    else stopped = f->error().message;
  }
  EXPECT_EQ(frames, 2);
  ASSERT_TRUE(stopped.has_value());
  EXPECT_NE(stopped->find("topic /points: message 2: truncated: the record at byte"), std::string::npos) << *stopped;
  EXPECT_NE(stopped->find("truncated"), std::string::npos) << *stopped;
  EXPECT_TRUE((*source)->last_error()->fatal);
}

// ---------------------------------------------------------------- split bags and skip_to

TEST(Rosbag2Split, AFolderOfSeveralFilesIsOneSourceNumberedAcrossThem) {
  LIDARQ_REQUIRE_DATA();
  // Frames 0 and 1 (and their /chatter messages) in run_0, frame 2 in run_1.
  for (const char* storage : {"sqlite3", "mcap"}) {
    const auto e = MessageEncoding::cdr;
    const std::string dir = test::split_rosbag2(std::string("split_") + storage, storage,
                                                records_of(test_frames(), e), 4);
    ASSERT_FALSE(dir.empty());
    expect_frames_are_the_bins(dir, storage == std::string("mcap") ? "mcap" : "rosbag2-sqlite");
    auto source = open_frame_source(dir, default_frame_setup());
    ASSERT_TRUE(source.ok()) << source.error().message;
    auto summary = (*source)->summary_json();
    ASSERT_TRUE(summary.ok());
    EXPECT_NE(summary->find(R"("topic": "/points", "type": "sensor_msgs/msg/PointCloud2", "messages": 3, "start_ns": 1317000000123456789)"),
              std::string::npos) << "the files' counts and times summed: " << *summary;
    const std::string ext = storage == std::string("mcap") ? ".mcap" : ".db3";
    EXPECT_NE(summary->find(R"("files": ["run_0)" + ext + R"(", "run_1)" + ext + "\"]"), std::string::npos)
        << *summary;
  }
}

TEST(Rosbag2Split, AMissingFileIsAnErrorNamingIt) {
  LIDARQ_REQUIRE_DATA();
  const std::string dir = test::split_rosbag2("split_missing", "sqlite3",
                                              records_of(test_frames(), MessageEncoding::cdr), 4);
  ASSERT_FALSE(dir.empty());
  fs::remove(fs::path(dir) / "run_1.db3");
  auto source = open_frame_source(dir, default_frame_setup());
  ASSERT_FALSE(source.ok());
  EXPECT_NE(source.error().message.find("run_1.db3"), std::string::npos) << source.error().message;
}

/// skip_to(k) on a fresh source of `path` lands where reading through does: frame k, the same
/// points and record; skip_to(n) ends the source, skip_to(n + 1) is past its end.
void expect_skip_lands_as_reading_through(const std::string& path) {
  SCOPED_TRACE(path);
  std::vector<SourceFrame> through;
  {
    auto source = open_frame_source(path, default_frame_setup());
    ASSERT_TRUE(source.ok()) << source.error().message;
    while (auto f = (*source)->next()) {
      ASSERT_TRUE(f->ok()) << f->error().message;
      through.push_back(std::move(**f));
    }
  }
  ASSERT_EQ(through.size(), 3u);
  for (std::size_t k = 0; k <= through.size() + 1; ++k) {
    SCOPED_TRACE(k);
    auto source = open_frame_source(path, default_frame_setup());
    ASSERT_TRUE(source.ok());
    auto skipped = (*source)->skip_to(static_cast<int64_t>(k));
    if (k > through.size()) {
      ASSERT_FALSE(skipped.ok());
      EXPECT_NE(skipped.error().message.find("frame 4 is past the end (the source has 3 frames)"),
                std::string::npos) << skipped.error().message;
      continue;
    }
    ASSERT_TRUE(skipped.ok()) << skipped.error().message;
    auto f = (*source)->next();
    if (k == through.size()) {
      EXPECT_FALSE(f.has_value());
      continue;
    }
    ASSERT_TRUE(f && f->ok());
    EXPECT_EQ((*f)->frame_index, static_cast<int64_t>(k));
    EXPECT_EQ((*f)->record_fields, through[k].record_fields);
    EXPECT_EQ(std::get<PointCloud>((*f)->frame).x, std::get<PointCloud>(through[k].frame).x);
    auto after = (*source)->next();  // and reading goes on from there
    EXPECT_EQ(after.has_value(), k + 1 < through.size());
  }
}

TEST(BagSkip, LandsWhereReadingThroughDoesInEveryContainerWithAndWithoutIndex) {
  LIDARQ_REQUIRE_DATA();
  const auto cdr = records_of(test_frames(), MessageEncoding::cdr);
  // Three messages a chunk: chunks of two frames, which a skip of one must open.
  expect_skip_lands_as_reading_through(write_mcap("skip_indexed.mcap", cdr, {.messages_per_chunk = 3}));
  expect_skip_lands_as_reading_through(
      write_mcap("skip_no_summary.mcap", cdr, {.compression = "lz4", .summary = false}));
  expect_skip_lands_as_reading_through(
      write_mcap("skip_plain.mcap", cdr, {.chunked = false, .compression = "", .summary = false}));
  const std::string bag = ros1_fixture("lz4");
  ASSERT_FALSE(bag.empty());
  expect_skip_lands_as_reading_through(bag);
  expect_skip_lands_as_reading_through(unindexed_copy(bag, "skip_unindexed.bag"));
  const std::string db = test::fixture("skip.db3");
  ASSERT_TRUE(test::write_rosbag2_sqlite(db, cdr).ok());
  expect_skip_lands_as_reading_through(db);
  for (const char* storage : {"sqlite3", "mcap"})
    expect_skip_lands_as_reading_through(
        test::split_rosbag2(std::string("skip_split_") + storage, storage, cdr, 4));
}

/// The byte offset of the first MCAP record of opcode `op` (the records walked from the magic).
std::size_t first_mcap_record(const std::string& bytes, uint8_t op) {
  std::size_t at = 8;
  while (at + 9 <= bytes.size()) {
    uint64_t len = 0;
    std::memcpy(&len, bytes.data() + at + 1, 8);
    if (static_cast<uint8_t>(bytes[at]) == op) return at;
    at += 9 + len;
  }
  return std::string::npos;
}

TEST(BagSkip, AnIndexPassesTheChunksBeforeTheFrameUnread) {
  LIDARQ_REQUIRE_DATA();
  // The chunks a seek passes are spoilt: reading from the front stumbles on them, skip_to does
  // not, so it did not read them.
  std::string path = write_mcap("skip_spoilt.mcap", records_of(test_frames(), MessageEncoding::cdr),
                                {.compression = "", .messages_per_chunk = 2});
  std::string bytes = read_bytes(path);
  const std::size_t chunk = first_mcap_record(bytes, 0x06);
  ASSERT_NE(chunk, std::string::npos);
  bytes[chunk + 4000] ^= 0x40;  // the first frame's points: the chunk's CRC fails
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;

  const std::string good = ros1_fixture("bz2");
  ASSERT_FALSE(good.empty());
  std::string bag = read_bytes(good);
  std::size_t second = bag.find("compression=bz2");
  second = bag.find("compression=bz2", second + 1);  // the chunk of frame 1
  ASSERT_NE(second, std::string::npos);
  for (int k = 0; k < 64; ++k) bag[second + 200 + k] = static_cast<char>(k * 37);
  const std::string spoilt_bag = test::fixture("skip_spoilt.bag");
  std::ofstream(spoilt_bag, std::ios::binary) << bag;

  for (const auto& [file, k] : {std::pair{path, 1}, std::pair{spoilt_bag, 2}}) {
    SCOPED_TRACE(file);
    auto front = open_frame_source(file, default_frame_setup());
    ASSERT_TRUE(front.ok());
    bool stumbled = false;
    while (auto f = (*front)->next()) stumbled = stumbled || !f->ok();
    EXPECT_TRUE(stumbled) << "the spoilt chunk is an error when read";
    auto source = open_frame_source(file, default_frame_setup());
    ASSERT_TRUE(source.ok());
    ASSERT_TRUE((*source)->skip_to(k).ok());
    auto f = (*source)->next();
    ASSERT_TRUE(f && f->ok()) << (f ? f->error().message : "end");
    EXPECT_EQ((*f)->frame_index, k);
    EXPECT_NE((*f)->record_fields.find(std::to_string(stamp_of(k))), std::string::npos)
        << (*f)->record_fields;
  }
}

TEST(Info, ListsTopicsTypesCountsAndTimeRange) {
  LIDARQ_REQUIRE_DATA();
  const std::string path = two_cloud_topics_mcap("info.mcap");
  auto text = test::run_cli("info " + path);
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("kind: mcap"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("start: 1317000000.123456789"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("/points_front sensor_msgs/msg/PointCloud2 1"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("/chatter      std_msgs/msg/String         2        1317000000.123456789"),
            std::string::npos) << text.out;
  auto json = test::run_cli("info --json --topic /points " + path);
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_EQ(json.out.rfind(R"({"kind": "mcap", "path": ")", 0), 0u) << json.out;
  EXPECT_NE(json.out.find(R"("topic": "/points", "messages": 5)"), std::string::npos) << json.out;
  auto bad = test::run_cli("info " + test::data_path("kitti_hdl64/000000.bin") + " /nonexistent.bag");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.out.find("kind: frame-file"), std::string::npos) << bad.out;
  EXPECT_NE(bad.err.find("/nonexistent.bag: cannot open"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace lidarq

namespace lidarq {
namespace {

TEST(Ros1Bag, HandWrittenBagOfTheFormatSpecIsRead) {
  // The format 2.0 records written field by field (support/ros_writers), not by rosbag: the
  // reader follows the spec, not one writer's habits (no index, no padding, no conn_count).
  PointCloud c;
  for (int i = 0; i < 5; ++i) c.push_back(1.0f + i, 2.0f, -1.0f, 0.5f * i);
  const auto m = test::cloud2_of(c, 3, 4);
  const std::string path = test::fixture("hand.bag");
  std::ofstream(path, std::ios::binary) << test::unindexed_ros1_bag(
      {{"/points", "sensor_msgs/PointCloud2", 3000000004, test::serialize_ros1(m)},
       {"/chatter", "std_msgs/String", 3000000005, std::string("\2\0\0\0hi", 6)}});
  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok()) << source.error().message;
  auto f = (*source)->next();
  ASSERT_TRUE(f && f->ok()) << (f ? f->error().message : "");
  EXPECT_EQ(std::get<PointCloud>((*f)->frame).x, c.x);
  EXPECT_EQ(std::get<PointCloud>((*f)->frame).intensity, c.intensity);
  EXPECT_EQ((*f)->timestamp, 3.000000004);
  EXPECT_FALSE((*source)->next().has_value());
}

}  // namespace
}  // namespace lidarq
