// e2e/<container>/<sensor>/<backend>: what `lidarq scan` does with a packet capture or a ROS
// recording, frame by frame: the frame read from the container into one SourceFrame
// (next_into: packets decoded into a range image, or a PointCloud2 message decoded into
// points), turned into its image (projected, with the input checks, on a reused FrameReader)
// and scored into a kept FrameScore. A source
// that runs out is opened again inside the timing, as a sequence of files would be. The
// OS-1-128 capture is the real one; the recordings hold KITTI frame 000000 ten times
// (bench_bags.hpp). Self-registering, beside the file inputs' e2e cases (pipeline_cases.cpp).

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "alloc_counter.hpp"
#include "bench_bags.hpp"
#include "data_dir.hpp"
#include "frame_usage.hpp"
#include "lidarq/devices.hpp"
#include "lidarq/frame_reader.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq::bench {
namespace {

struct ContainerInput {
  std::string name, sensor;  // the case's <container> and <sensor>
  std::string path;          // for a recording, empty until its first case writes it
  FrameSetup setup;
  std::string bag_format;    // a recording's (bench_bags.hpp), empty for a capture
};

void run_container(benchmark::State& state, const ContainerInput& in, Scorer& scorer) {
  auto skip = [&](const std::string& why) { state.SkipWithError(why.c_str()); };
  std::unique_ptr<FrameSource> source;
  FrameReader reader(in.setup);
  SourceFrame read;  // one frame read into again and again: the source recycles its buffers
  SetupFrame frame;
  FrameScore score;
  double points = 0;
  uint64_t opens = 0;
  // The next frame's image in `frame`, the source opened again after its last (a long capture
  // is opened once: the steady counter leaves the openings out).
  auto next = [&]() -> Status {
    for (int tries = 0; tries < 2; ++tries) {
      if (!source) {
        auto opened = open_frame_source(in.path, in.setup);
        if (!opened) return opened.error();
        source = std::move(opened).value();
        ++opens;
      }
      auto got = source->next_into(read);
      if (!got) return got.error();
      if (!*got) {
        source.reset();
        continue;
      }
      if (auto* cloud = std::get_if<PointCloud>(&read.frame)) return reader.image_of(*cloud, frame);
      return reader.image_of(std::get<RangeImage>(read.frame), frame);
    }
    return fail(Errc::invalid_argument, in.path + ": no frames");
  };
  for (int warm = 0; warm < 2 * kBagMessages; ++warm) {  // the scorer's start-up too
    if (auto ok = next(); !ok) return skip(ok.error().message);
    if (auto ok = scorer.score_into(frame.image, in.setup.metric, score); !ok)
      return skip(ok.error().message);
  }
  opens = 0;
  const Usage usage;
  uint64_t steady_frames = 0, steady_allocs = 0;  // frames read without opening the source
  uint64_t steady_heap = 0;
  for (auto _ : state) {
    const uint64_t allocs = allocation_count(), opened = opens;
    const uint64_t heap = heap_allocation_count().value_or(0);
    if (auto ok = next(); !ok) return skip(ok.error().message);
    if (auto ok = scorer.score_into(frame.image, in.setup.metric, score); !ok)
      return skip(ok.error().message);
    benchmark::DoNotOptimize(score.moran.data());
    points += static_cast<double>(frame.stats.points_in);
    if (opens == opened) {
      ++steady_frames;
      steady_allocs += allocation_count() - allocs;
      steady_heap += heap_allocation_count().value_or(0) - heap;
    }
  }
  const auto frames = static_cast<double>(state.iterations());
  usage.report(state, frames);
  // allocs/frame counts the openings (and their first frames' set-up) too; the _steady
  // counters are over the frames read from a source already open.
  state.counters["opens/frame"] = static_cast<double>(opens) / frames;
  if (steady_frames > 0) {
    const auto steady = static_cast<double>(steady_frames);
    state.counters["allocs/frame_steady"] = static_cast<double>(steady_allocs) / steady;
    if (heap_allocation_count())
      state.counters["heap_allocs/frame_steady"] = static_cast<double>(steady_heap) / steady;
  }
  using benchmark::Counter;
  state.counters["frames/s"] = Counter(1, Counter::kIsIterationInvariantRate);
  state.counters["points/s"] = Counter(points, Counter::kIsRate);
}

const bool registered = [] {
  static std::vector<ContainerInput> inputs;
  auto setup_of = [](const std::string& sensor) {
    SetupRequest r;
    r.flags.sensor = sensor;
    return make_frame_setup(r);
  };
  const std::string ouster = data_dir() + "/ouster_pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  if (std::filesystem::exists(ouster))
    if (auto s = setup_of("os1-128")) inputs.push_back({"ouster-pcap", "os1-128", ouster, *s, ""});
  for (const char* format : {"ros1-lz4", "mcap-zstd"})
    if (auto s = setup_of("hdl64")) inputs.push_back({format, "hdl64", "", *s, format});
  static std::vector<std::pair<std::string, std::unique_ptr<Scorer>>> scorers;
  if (auto cpu = make_scorer(Backend::cpu)) scorers.emplace_back("cpu", std::move(cpu).value());
  if (auto devices = list_devices(); devices && !devices->empty())
    if (auto vk = make_scorer(Backend::vulkan)) scorers.emplace_back("vulkan", std::move(vk).value());
  for (ContainerInput& in : inputs)
    for (auto& [backend, scorer] : scorers) {
      ContainerInput* i = &in;
      Scorer* s = scorer.get();
      benchmark::RegisterBenchmark(
          fmt::format("e2e/{}/{}/{}", in.name, in.sensor, backend).c_str(),
          [i, s](benchmark::State& st) {
            // A recording is written on the case's first run (not at registration: a filter
            // that leaves it out writes none); bench_bag keeps it, or that it cannot.
            if (!i->bag_format.empty()) i->path = bench_bag(i->bag_format);
            if (i->path.empty())
              return st.SkipWithError("cannot write the recording (no data folder or no python3-rosbag)");
            run_container(st, *i, *s);
          })
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
    }
  return true;
}();

}  // namespace
}  // namespace lidarq::bench
