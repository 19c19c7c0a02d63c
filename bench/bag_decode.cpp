// decode/bag-<format>: a ROS recording of ten 64-beam clouds (KITTI HDL-64 frame 000000,
// ~120k points, float32 x y z intensity) opened and read to the end through open_frame_source,
// every message decoded into a PointCloud. The rate is in frames per second; the target
// is 50x the recorded 10 Hz, 500 frames/s. Self-registering (no edit to main.cpp): the bags are
// written to a temp folder on the case's first run, by the tests' spec-following writers (ROS 1
// bags by python3-rosbag, skipped where it is not installed). decode/bag-<method>-decompress-only
// times the compression libraries alone on the same message, for what no reader can go below.

#include <benchmark/benchmark.h>

#include <bzlib.h>
#include <lz4frame.h>
#include <unistd.h>
#include <zstd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "lidarq/frame_setup.hpp"
#include "bench_bags.hpp"
#include "data_dir.hpp"
#include "io/ros/decompress.hpp"
#include "scratch_dir.hpp"
#include "lidarq/frame_source.hpp"
#include "support/ros_writers.hpp"

namespace lidarq::bench {
namespace {

constexpr int kMessages = kBagMessages;

}  // namespace

std::string bench_bag(const std::string& format) {
  static std::map<std::string, std::string> made;
  if (made.count(format)) return made[format];
  std::string& path = made[format];
  auto cloud = read_bin(data_dir() + "/kitti_hdl64/000000.bin", BinFields::xyzi);
  if (!cloud) return path;
  const bool ros1 = format.rfind("ros1", 0) == 0;
  std::vector<test::BagRecord> records;
  for (int i = 0; i < kMessages; ++i) {
    const auto m = test::cloud2_of(*cloud, 1317000000 + i / 10, 100000000u * (i % 10));
    const int64_t t = 1317000000LL * 1000000000LL + i * 100000000LL;
    records.push_back(ros1 ? test::BagRecord{"/points", "sensor_msgs/PointCloud2", t, test::serialize_ros1(m)}
                           : test::BagRecord{"/points", "sensor_msgs/msg/PointCloud2", t, test::serialize_cdr(m)});
  }
  const std::string out = (scratch_dir() / (format + (ros1 ? ".bag" : format == "rosbag2-sqlite" ? ".db3" : ".mcap"))).string();
  if (ros1) {
    if (!test::write_ros1_bags({{out, format.substr(5)}}, records)) return path;
  } else if (format == "rosbag2-sqlite") {
    if (!test::write_rosbag2_sqlite(out, records)) return path;
  } else {
    const std::string compression = format.substr(5);  // mcap-zstd, mcap-lz4, mcap-none
    test::McapWriter w({.compression = compression == "none" ? "" : compression, .messages_per_chunk = 1});
    const uint16_t ch = w.add_channel("/points", "sensor_msgs/msg/PointCloud2");
    for (const auto& r : records) w.add_message(ch, static_cast<uint64_t>(r.time_ns), r.data);
    std::ofstream(out, std::ios::binary) << w.finish();
  }
  path = out;
  return path;
}

namespace {

void decode_bag(benchmark::State& state, const std::string& format) {
  const std::string path = bench_bag(format);
  if (path.empty()) {
    state.SkipWithError("cannot write the recording (no data folder or no python3-rosbag)");
    return;
  }
  int64_t frames = 0;
  std::size_t points = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    auto source = open_frame_source(path, default_frame_setup());
    if (!source) {
      state.SkipWithError(source.error().message.c_str());
      return;
    }
    while (auto f = (*source)->next()) {
      if (!f->ok()) {
        state.SkipWithError(f->error().message.c_str());
        return;
      }
      points = std::get<PointCloud>((*f)->frame).size();
      benchmark::DoNotOptimize(points);
      ++frames;
    }
  }
  // The rates above are over the process's CPU time (all its threads); this one is over the
  // wall clock, what a pipelined read on several threads gives (meaningful on an idle machine).
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["x_10hz"] =
      benchmark::Counter(static_cast<double>(frames) / 10.0, benchmark::Counter::kIsRate);
  state.counters["x_10hz_wall"] = wall > 0 ? static_cast<double>(frames) / 10.0 / wall : 0.0;
  state.counters["points"] = static_cast<double>(points);
  state.SetBytesProcessed(static_cast<int64_t>(std::filesystem::file_size(path)) * state.iterations());
}

/// The libraries' own cost: one 64-beam message (ROS 2 CDR), compressed as the writers
/// compress chunks (zstd level 1, an LZ4 frame, bz2 level 9 as python3-rosbag does), decompressed
/// kMessages times through the readers' Decompressor. Rates in the same units as decode/bag-*.
void decompress_only(benchmark::State& state, const std::string& method) {
  auto cloud = read_bin(data_dir() + "/kitti_hdl64/000000.bin", BinFields::xyzi);
  if (!cloud) {
    state.SkipWithError("no data folder");
    return;
  }
  const std::string raw = test::serialize_cdr(test::cloud2_of(*cloud, 1317000000, 0));
  std::string packed;
  if (method == "zstd") {
    packed.resize(ZSTD_compressBound(raw.size()));
    packed.resize(ZSTD_compress(packed.data(), packed.size(), raw.data(), raw.size(), 1));
  } else if (method == "lz4") {
    packed.resize(LZ4F_compressFrameBound(raw.size(), nullptr));
    packed.resize(LZ4F_compressFrame(packed.data(), packed.size(), raw.data(), raw.size(), nullptr));
  } else {
    auto n = static_cast<unsigned int>(raw.size() + raw.size() / 100 + 600);
    packed.resize(n);
    if (BZ2_bzBuffToBuffCompress(packed.data(), &n, const_cast<char*>(raw.data()),
                                 static_cast<unsigned int>(raw.size()), 9, 0, 0) != BZ_OK) {
      state.SkipWithError("bz2 compression failed");
      return;
    }
    packed.resize(n);
  }
  ros::Decompressor d;
  int64_t frames = 0;
  for (auto _ : state) {
    for (int i = 0; i < kMessages; ++i) {
      auto out = d.decompress(method, packed, raw.size());
      if (!out) {
        state.SkipWithError(out.error().message.c_str());
        return;
      }
      benchmark::DoNotOptimize(out->data());
      ++frames;
    }
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["x_10hz"] =
      benchmark::Counter(static_cast<double>(frames) / 10.0, benchmark::Counter::kIsRate);
  state.SetBytesProcessed(static_cast<int64_t>(raw.size()) * frames);
}

const bool registered = [] {
  for (const char* f : {"ros1-none", "ros1-lz4", "ros1-bz2", "mcap-none", "mcap-lz4", "mcap-zstd",
                        "rosbag2-sqlite"})
    // The chunks are decompressed on worker threads: CPU time is the process's, all threads.
    benchmark::RegisterBenchmark((std::string("decode/bag-") + f).c_str(),
                                 [f](benchmark::State& s) { decode_bag(s, f); })
        ->MeasureProcessCPUTime()
        ->Unit(benchmark::kMillisecond);
  for (const char* m : {"lz4", "bz2", "zstd"})
    benchmark::RegisterBenchmark((std::string("decode/bag-") + m + "-decompress-only").c_str(),
                                 [m](benchmark::State& s) { decompress_only(s, m); })
        ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace lidarq::bench
