#include "vulkan_probes.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>

#include "vulkan/vulkan_scorer.hpp"

namespace lidarq::bench {
namespace {

using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

Result<std::unique_ptr<VulkanScorer>> make_on(int index) {
  ScorerOptions options;
  options.device = std::to_string(index);
  return make_vulkan_scorer(options, VulkanTuning{});
}

// One submission of a kernel that does nothing: record, submit, fence wait.
void run_empty(benchmark::State& state, int index) {
  auto scorer = make_on(index);
  if (!scorer) return state.SkipWithError(scorer.error().message.c_str());
  if (auto warm = (*scorer)->empty_submission_ms(); !warm)  // pipeline made outside the timing
    return state.SkipWithError(warm.error().message.c_str());
  double device_ms = 0;
  for (auto _ : state) {
    auto t = (*scorer)->empty_submission_ms();
    if (!t) return state.SkipWithError(t.error().message.c_str());
    device_ms += (*scorer)->last_device_time_ms().value_or(0.0);
  }
  state.counters["device_ms"] = benchmark::Counter(device_ms, benchmark::Counter::kAvgIterations);
}

// A fresh scorer each iteration: the time of its first frame is the iteration's time; its
// start-up, pipeline creation and second (warm) frame are counters.
void run_cold(benchmark::State& state, int index, const RangeImage& frame, const MetricConfig& config) {
  double startup = 0, pipelines = 0, warm = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto scorer = make_on(index);
    if (!scorer) return state.SkipWithError(scorer.error().message.c_str());
    const auto t1 = Clock::now();
    auto first = (*scorer)->score(frame, config);
    const auto t2 = Clock::now();
    auto second = (*scorer)->score(frame, config);
    const auto t3 = Clock::now();
    if (!first || !second) return state.SkipWithError("scoring failed");
    state.SetIterationTime(ms(t1, t2) / 1e3);
    startup += ms(t0, t1);
    pipelines += (*scorer)->pipeline_creation_ms();
    warm += ms(t2, t3);
  }
  using benchmark::Counter;
  state.counters["startup_ms"] = Counter(startup, Counter::kAvgIterations);
  state.counters["pipelines_ms"] = Counter(pipelines, Counter::kAvgIterations);
  state.counters["warm_frame_ms"] = Counter(warm, Counter::kAvgIterations);
}

}  // namespace

void register_vulkan_probes(const DeviceInfo& device, const RangeImage& frame,
                            const MetricConfig& config, const std::string& what) {
  const std::string prefix = "vulkan/" + std::to_string(device.index) + "/";
  const int index = device.index;
  benchmark::RegisterBenchmark((prefix + "empty_submission").c_str(),
                               [index](benchmark::State& s) { run_empty(s, index); })
      ->UseRealTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark((prefix + "cold_start/" + what).c_str(),
                               [index, frame, config](benchmark::State& s) {
                                 run_cold(s, index, frame, config);
                               })
      ->UseManualTime()
      ->Iterations(3)
      ->Unit(benchmark::kMillisecond);
}

}  // namespace lidarq::bench
