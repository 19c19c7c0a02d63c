// Writes the seed corpus of every fuzz target under DIR/<target>/: small valid files made by
// the project's own writers, so each fuzzer starts from inputs that get past the header and
// into the data. Generated at fuzzing time, never committed.
//
//   fuzz_make_seeds DIR

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/pcap/udp_capture.hpp"
#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "support/ros_writers.hpp"

namespace {

using namespace lidarq;

PointCloud small_cloud(bool rings) {
  PointCloud c;
  for (int i = 0; i < 12; ++i) {
    c.push_back(1.0f + i, -0.5f * i, 0.25f * (i % 3), 0.1f * i);
    if (rings) c.ring.push_back(static_cast<uint16_t>(i % 4));
  }
  return c;
}

int check(const Status& s) {
  if (s) return 0;
  std::fprintf(stderr, "fuzz_make_seeds: %s\n", s.error().message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds DIR\n");
    return 2;
  }
  namespace fs = std::filesystem;
  const fs::path root = argv[1];
  for (const char* t : {"pcd", "ply", "bin", "csv", "npy", "label", "elevations", "metric",
                        "pointcloud2", "ros1_bag", "mcap", "rosbag2", "capture", "velodyne", "ouster"})
    fs::create_directories(root / t);
  auto at = [&](const char* target, const std::string& name) { return (root / target / name).string(); };
  int bad = 0;
  for (bool rings : {false, true}) {
    const PointCloud c = small_cloud(rings);
    const std::string tag = rings ? "_ring" : "";
    for (auto e : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed})
      bad += check(write_pcd(at("pcd", std::string(to_string(e)) + tag + ".pcd"), c, e));
    for (auto e : {PlyEncoding::ascii, PlyEncoding::binary_little_endian, PlyEncoding::binary_big_endian})
      bad += check(write_ply(at("ply", std::string(to_string(e)) + tag + ".ply"), c, e));
    bad += check(write_csv(at("csv", "cloud" + tag + ".csv"), c));
    bad += check(write_bin(at("bin", std::string(rings ? "xyzir" : "xyzi") + ".bin"), c,
                           rings ? BinFields::xyzir : BinFields::xyzi));
  }
  ImageGeometry g;
  g.rows = 4;
  g.cols = 8;
  RangeImage im = RangeImage::empty(g);
  for (int i = 0; i < g.pixels(); ++i) {
    im.range[i] = i % 5 == 0 ? 0.0f : 5.0f + 0.1f * i;
    im.intensity[i] = 0.01f * i;
  }
  bad += check(write_npy(at("npy", "f32.npy"), im, NpyDtype::float32));
  bad += check(write_npy(at("npy", "f64.npy"), im, NpyDtype::float64));

  std::string labels;
  for (uint32_t l : {0u, 1u, 40u, 0x00050030u, 252u, 0xFFFFFFFFu}) labels.append(reinterpret_cast<const char*>(&l), 4);
  bad += check(io::write_file(at("label", "six.label"), labels));
  bad += check(io::write_file(at("elevations", "hdl32.txt"),
                              "# beam angles\n10.67\n9.33\n-30.67\n-1.33 # a comment\n\n0.0\n"));

  // The metric's input is a few shape and flag bytes, then (range, intensity) float pairs.
  for (uint8_t flags : {0, 1, 2, 4, 16}) {
    std::string m = {char(7), char(1), char(15), char(1), char(flags)};
    if (flags & 4) {
      const float gamma = 0.5f, k = 1.0f;
      m.append(reinterpret_cast<const char*>(&gamma), 4).append(reinterpret_cast<const char*>(&k), 4);
    }
    if (flags & 16) m.append(8, char(3));
    for (int i = 0; i < 8 * 16; ++i) {
      const float r = i % 7 == 0 ? 0.0f : 10.0f + (i % 16) * 0.3f + (i / 16) * 0.05f;
      const float s = 0.2f + 0.001f * i;
      m.append(reinterpret_cast<const char*>(&r), 4).append(reinterpret_cast<const char*>(&s), 4);
    }
    bad += check(io::write_file(at("metric", "flags" + std::to_string(flags)), m));
  }
  // ROS recordings of a small cloud (with rings: a uint16 field), by the tests' writers.
  for (bool rings : {false, true}) {
    const auto m = test::cloud2_of(small_cloud(rings), 7, 8);
    const std::string tag = rings ? "_ring" : "";
    bad += check(io::write_file(at("pointcloud2", "ros1" + tag), "\x00" + test::serialize_ros1(m)));
    bad += check(io::write_file(at("pointcloud2", "cdr" + tag), "\x01" + test::serialize_cdr(m)));
    const std::vector<test::BagRecord> ros1 = {
        {"/points", "sensor_msgs/PointCloud2", 7000000008, test::serialize_ros1(m)},
        {"/chatter", "std_msgs/String", 7000000009, std::string("\2\0\0\0hi", 6)}};
    bad += check(io::write_file(at("ros1_bag", "unindexed" + tag + ".bag"), test::unindexed_ros1_bag(ros1)));
    const std::vector<test::BagRecord> cdr = {
        {"/points", "sensor_msgs/msg/PointCloud2", 7000000008, test::serialize_cdr(m)},
        {"/chatter", "std_msgs/msg/String", 7000000009, std::string("\0\1\0\0\3\0\0\0hi\0", 11)}};
    for (const char* c : {"", "zstd", "lz4"}) {
      for (bool summary : {false, true}) {
        test::McapWriter w({.chunked = c[0] != 0 || summary, .compression = c, .summary = summary});
        const uint16_t p = w.add_channel("/points", "sensor_msgs/msg/PointCloud2");
        const uint16_t q = w.add_channel("/chatter", "std_msgs/msg/String");
        w.add_message(p, 1, cdr[0].data);
        w.add_message(q, 2, cdr[1].data);
        bad += check(io::write_file(
            at("mcap", fmt::format("{}{}{}.mcap", c[0] ? c : "none", summary ? "_summary" : "", tag)),
            w.finish()));
      }
    }
    bad += check(test::write_rosbag2_sqlite(at("rosbag2", "run" + tag + ".db3"), cdr));
  }
  // Captures: VLP-16 data packets (product ID 0x22, strongest), whole and in fragments.
  std::vector<pcap::DatagramToWrite> packets;
  std::string velodyne(1, char(0));
  for (int k = 0; k < 30; ++k) {
    std::vector<uint8_t> p(1206, 0);
    for (int b = 0; b < 12; ++b) {
      p[b * 100] = 0xff;
      p[b * 100 + 1] = 0xee;
      const int az = ((k * 12 + b) * 40) % 36000;
      p[b * 100 + 2] = static_cast<uint8_t>(az);
      p[b * 100 + 3] = static_cast<uint8_t>(az >> 8);
      for (int c = 0; c < 32; ++c) p[b * 100 + 4 + 3 * c] = static_cast<uint8_t>(100 + c);
    }
    const auto stamp = static_cast<uint32_t>(k * 1327);
    std::memcpy(p.data() + 1200, &stamp, 4);
    p[1204] = 0x37;
    p[1205] = 0x22;
    packets.push_back({1.0 + k * 1.327e-3, 2368, p});
    if (k < 3) velodyne.append(reinterpret_cast<const char*>(p.data()), p.size());
  }
  bad += check(pcap::write_udp_capture(at("capture", "vlp16.pcap"), packets));
  bad += check(pcap::write_udp_capture(at("capture", "vlp16_fragments.pcap"), packets, 600, true));
  bad += check(io::write_file(at("velodyne", "vlp16"), velodyne));
  // Ouster: 2 beams, 8 columns, 4 per packet, RNG15_RFL8_NIR8 (packets of 32 + 4 * 20 + 32).
  const std::string meta =
      R"({"prod_line": "OS-1-2", "prod_sn": "1", "beam_altitude_angles": [1.0, -1.0],)"
      R"( "lidar_mode": "8x10", "data_format": {"pixels_per_column": 2, "columns_per_frame": 8,)"
      R"( "columns_per_packet": 4, "pixel_shift_by_row": [1, 0], "column_window": [0, 7],)"
      R"( "udp_profile_lidar": "RNG15_RFL8_NIR8"}})";
  std::string ouster = {char(meta.size() & 0xff), char(meta.size() >> 8)};
  ouster += meta;
  for (int frame = 0; frame < 2; ++frame)
    for (int half = 0; half < 2; ++half) {
      std::string p(144, '\0');
      p[2] = static_cast<char>(frame);
      for (int c = 0; c < 4; ++c) {
        char* col = p.data() + 32 + c * 20;
        col[8] = static_cast<char>(half * 4 + c);
        col[10] = 1;  // valid
        col[12] = 40;
        col[16] = 50;
      }
      ouster += p;
    }
  bad += check(io::write_file(at("ouster", "rng15"), ouster));
  return bad == 0 ? 0 : 1;
}
