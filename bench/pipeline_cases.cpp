#include "pipeline_cases.hpp"

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "data_dir.hpp"
#include "scratch_dir.hpp"
#include "frame_usage.hpp"
#include "core/beam_rows.hpp"
#include "core/project_points.hpp"
#include "lidarq/devices.hpp"
#include "lidarq/frame_reader.hpp"
#include "lidarq/input_checks.hpp"
#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/projector.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/sensors.hpp"
#include "ouster_frames.hpp"
#include "vulkan/vulkan_scorer.hpp"

namespace lidarq::bench {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> kitti_paths() {
  std::vector<std::string> out;
  for (int i = 0; i < 6; ++i) {
    const std::string p = fmt::format("{}/kitti_hdl64/{:06d}.bin", data_dir(), i);
    if (fs::exists(p)) out.push_back(p);
  }
  return out;
}

// --- project/<sensor>/<path> -------------------------------------------------------------

struct ProjectInput {
  std::string sensor;  // a preset
  std::vector<PointCloud> clouds;
  std::string source;
};

void run_project(benchmark::State& state, const ProjectInput& in, int threads) {
  auto preset = sensor_preset(in.sensor);
  if (!preset) {
    state.SkipWithError(preset.error().message.c_str());
    return;
  }
  const ImageGeometry& g = preset->geometry;
  std::unique_ptr<Projector> projector;
  if (threads > 0) projector = std::make_unique<Projector>(threads == 99 ? 0 : threads);
  RangeImage image;
  std::size_t f = 0;
  double points = 0, exact = 0;
  for (int warm = 0; projector && warm < 2; ++warm)
    for (const PointCloud& c : in.clouds) (void)projector->project(c, g, nullptr, image);
  const Usage usage;
  for (auto _ : state) {
    const PointCloud& c = in.clouds[f++ % in.clouds.size()];
    if (projector) {
      if (auto ok = projector->project(c, g, nullptr, image); !ok) {
        state.SkipWithError(ok.error().message.c_str());
        break;
      }
      exact += static_cast<double>(projector->exact_points());
    } else {
      auto ref = detail::project_reference(c, g, nullptr);
      benchmark::DoNotOptimize(ref);
    }
    points += static_cast<double>(c.size());
  }
  using benchmark::Counter;
  state.counters["frames/s"] = Counter(1, Counter::kIsIterationInvariantRate);
  state.counters["points/s"] = Counter(points, Counter::kIsRate);
  if (projector)
    state.counters["exact/frame"] = exact / static_cast<double>(state.iterations());
  usage.report(state, static_cast<double>(state.iterations()));
  state.SetLabel(in.source);
}

// --- checks/<sensor> ------------------------------------------------------------------------

// The input checks of one frame as FrameReader runs them (input_checks.hpp, check_cloud with
// the projection's landing): the frames projected once outside the timing, each check run on
// its own frame's landing. What a scan spends on them beside the projection and the scoring.
void run_checks(benchmark::State& state, const ProjectInput& in) {
  auto preset = sensor_preset(in.sensor);
  if (!preset) {
    state.SkipWithError(preset.error().message.c_str());
    return;
  }
  FrameSetup setup = default_frame_setup();
  setup.geometry = preset->geometry;
  setup.sensor = in.sensor;
  // One projector a frame: a landing is valid until its projector's next frame.
  std::vector<std::unique_ptr<Projector>> projectors;
  std::vector<ProjectionStats> stats(in.clouds.size());
  std::vector<PointLanding> landings;
  RangeImage image;
  for (std::size_t i = 0; i < in.clouds.size(); ++i) {
    projectors.push_back(std::make_unique<Projector>(1));
    if (auto ok = projectors.back()->project(in.clouds[i], setup.geometry, nullptr, image, &stats[i]);
        !ok) {
      state.SkipWithError(ok.error().message.c_str());
      return;
    }
    landings.push_back(projectors.back()->last_landing());
  }
  for (std::size_t i = 0; i < in.clouds.size(); ++i)  // warm: thread_local scratch sized
    benchmark::DoNotOptimize(check_cloud(in.clouds[i], setup, stats[i], &landings[i]));
  std::size_t f = 0;
  double points = 0;
  const uint64_t one_pass = detail::measured_row_guesses_taken();
  const Usage usage;
  for (auto _ : state) {
    const std::size_t i = f++ % in.clouds.size();
    benchmark::DoNotOptimize(check_cloud(in.clouds[i], setup, stats[i], &landings[i]));
    points += static_cast<double>(in.clouds[i].size());
  }
  using benchmark::Counter;
  state.counters["frames/s"] = Counter(1, Counter::kIsIterationInvariantRate);
  state.counters["points/s"] = Counter(points, Counter::kIsRate);
  // Frames whose measured rows were gathered in the counting pass (last frame's rows right).
  state.counters["one_pass_share"] =
      static_cast<double>(detail::measured_row_guesses_taken() - one_pass) /
      static_cast<double>(state.iterations());
  usage.report(state, static_cast<double>(state.iterations()));
  state.SetLabel(in.source);
}

// --- e2e/<input>/<sensor>/<backend>[/pipelined] -------------------------------------------

struct E2eInput {
  std::string name;  // kitti-bin, pcd, npy
  std::vector<std::string> paths;
};

// The next frame read and projected on a thread of its own while the caller scores the last:
// two frames, handed back and forth, so the steady state allocates nothing.
class TwoFramePipeline {
 public:
  TwoFramePipeline(const FrameSetup& setup, const std::vector<std::string>& paths)
      : reader_(setup), paths_(paths), thread_([this] { run(); }) {}
  ~TwoFramePipeline() {
    {
      std::lock_guard lock(m_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  // The next frame (valid until the following call), or its error.
  Status next(const SetupFrame*& out) {
    std::unique_lock lock(m_);
    cv_.wait(lock, [&] { return ready_; });
    // The caller is done with its last frame: that one is the reader's to fill next.
    ready_ = false;
    std::swap(front_, back_);
    cv_.notify_all();
    out = &frames_[front_];
    return status_[front_];
  }

 private:
  void run() {
    std::size_t k = 0;
    for (;;) {
      {
        std::unique_lock lock(m_);
        cv_.wait(lock, [&] { return stop_ || !ready_; });
        if (stop_) return;
      }
      status_[back_] = reader_.load(paths_[k++ % paths_.size()], frames_[back_]);
      std::lock_guard lock(m_);
      ready_ = true;
      cv_.notify_all();
    }
  }

  FrameReader reader_;
  const std::vector<std::string>& paths_;
  SetupFrame frames_[2];
  Status status_[2];
  int front_ = 0, back_ = 1;  // the caller's frame, the reader's
  bool ready_ = false, stop_ = false;
  std::mutex m_;
  std::condition_variable cv_;
  std::thread thread_;
};

// Scoring alone, of the images the e2e cases read: the rate the e2e cases are a share of.
void run_score_only(benchmark::State& state, const std::vector<RangeImage>& images,
                    const MetricConfig& config, Scorer& scorer) {
  (void)scorer.score(images[0], config);  // pipelines and caches built outside the timing
  std::size_t f = 0;
  FrameScore score;  // kept: the scorer refills it (Scorer::score_into)
  const Usage usage;
  for (auto _ : state) {
    if (auto ok = scorer.score_into(images[f++ % images.size()], config, score); !ok) {
      state.SkipWithError(ok.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(score.moran.data());
  }
  usage.report(state, static_cast<double>(state.iterations()));
  state.counters["frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void run_e2e(benchmark::State& state, const E2eInput& in, const FrameSetup& setup,
             Scorer& scorer, bool pipelined) {
  const MetricConfig& config = setup.metric;
  std::size_t f = 0;
  double points = 0;
  auto fail = [&](const Error& e) { state.SkipWithError(e.message.c_str()); };
  FrameScore score;  // kept across frames: the scorer refills it (score_into, collect_into)
  if (auto first = load_frame(in.paths[0], setup))  // the scorer's start-up, outside the timing
    (void)scorer.score(first->image, config);
  if (!pipelined) {
    FrameReader reader(setup);
    SetupFrame frame;
    for (int warm = 0; warm < 2 * static_cast<int>(in.paths.size()); ++warm)
      (void)reader.load(in.paths[static_cast<std::size_t>(warm) % in.paths.size()], frame);
    const Usage usage;
    for (auto _ : state) {
      if (auto ok = reader.load(in.paths[f++ % in.paths.size()], frame); !ok) return fail(ok.error());
      if (auto ok = scorer.score_into(frame.image, config, score); !ok) return fail(ok.error());
      benchmark::DoNotOptimize(score.moran.data());
      points += static_cast<double>(frame.stats.points_in);
    }
    usage.report(state, static_cast<double>(state.iterations()));
  } else {
    // Reading overlaps scoring; on Vulkan two frames are in flight (start k, collect k - 1).
    TwoFramePipeline pipe(setup, in.paths);
    const bool two = scorer.max_in_flight() > 1;
    std::optional<Ticket> pending;
    const SetupFrame* frame = nullptr;
    for (int warm = 0; warm < 2 * static_cast<int>(in.paths.size()); ++warm)
      (void)pipe.next(frame);
    const Usage usage;
    for (auto _ : state) {
      if (auto ok = pipe.next(frame); !ok) return fail(ok.error());
      points += static_cast<double>(frame->stats.points_in);
      auto t = scorer.start(frame->image, config);
      if (!t) return fail(t.error());
      if (pending) {
        if (auto ok = scorer.collect_into(*pending, score); !ok) return fail(ok.error());
        benchmark::DoNotOptimize(score.moran.data());
      }
      pending = *t;
      if (!two) {
        if (auto ok = scorer.collect_into(*pending, score); !ok) return fail(ok.error());
        pending.reset();
      }
    }
    if (pending) (void)scorer.collect_into(*pending, score);
    usage.report(state, static_cast<double>(state.iterations()));
  }
  using benchmark::Counter;
  state.counters["frames/s"] = Counter(1, Counter::kIsIterationInvariantRate);
  state.counters["points/s"] = Counter(points, Counter::kIsRate);
  if (auto* vk = dynamic_cast<VulkanScorer*>(&scorer))
    state.counters["upload_bytes/frame"] = static_cast<double>(vk->last_transfer_bytes().upload);
  state.SetLabel(fmt::format("{} files", in.paths.size()));
}

// e2e/kitti-bin/hdl64/vulkan/device-projection: each .bin read into a reused cloud and
// projected and scored on the device (start_points), two frames in flight; the host builds no
// image. No input checks (FrameReader's check_cloud needs the host's statistics).
void run_e2e_device(benchmark::State& state, const std::vector<std::string>& paths,
                    const FrameSetup& setup, VulkanScorer& scorer) {
  const MetricConfig& config = setup.metric;
  const ImageGeometry& g = setup.geometry;
  PointCloud cloud;
  ReadBuffers buffers;
  auto fail = [&](const Error& e) { state.SkipWithError(e.message.c_str()); };
  std::optional<Ticket> pending;
  std::size_t f = 0;
  double points = 0;
  FrameScore score;  // kept across frames: collect_into refills it
  auto frame = [&]() -> Status {
    LIDARQ_TRY(read_bin_into(paths[f++ % paths.size()], BinFields::xyzi, cloud, buffers));
    points += static_cast<double>(cloud.size());
    auto t = scorer.start_points(cloud, g, config);  // the cloud is free once it returns
    if (!t) return t.error();
    if (pending) {
      LIDARQ_TRY(scorer.collect_into(*pending, score));
      benchmark::DoNotOptimize(score.moran.data());
    }
    pending = *t;
    return {};
  };
  for (std::size_t warm = 0; warm < 2 * paths.size(); ++warm)
    if (auto ok = frame(); !ok) return fail(ok.error());
  points = 0;
  const Usage usage;
  for (auto _ : state)
    if (auto ok = frame(); !ok) return fail(ok.error());
  if (pending) (void)scorer.collect_into(*pending, score);
  usage.report(state, static_cast<double>(state.iterations()));
  using benchmark::Counter;
  state.counters["frames/s"] = Counter(1, Counter::kIsIterationInvariantRate);
  state.counters["points/s"] = Counter(points, Counter::kIsRate);
  state.counters["upload_bytes/frame"] = static_cast<double>(scorer.last_transfer_bytes().upload);
  state.SetLabel(fmt::format("{} files", paths.size()));
}

}  // namespace

void register_pipeline_cases() {
  const std::vector<std::string> kitti = kitti_paths();
  if (kitti.empty()) {
    fmt::print(stderr, "lidarq_bench: no project/ or e2e/ cases: KITTI frames not found in {}\n",
               data_dir());
    return;
  }
  static std::vector<ProjectInput> projects;
  ProjectInput hdl64{"hdl64", {}, "kitti 6 frames"};
  for (const auto& p : kitti)
    if (auto c = read_bin(p, BinFields::xyzi)) hdl64.clouds.push_back(std::move(c).value());
  projects.push_back(hdl64);
  // Real 128-beam frames: each Ouster capture's points onto its own preset's grid.
  for (OusterFrame& f : ouster128_frames(data_dir())) {
    if (projects.back().sensor != f.model)
      projects.push_back({f.model, {}, fmt::format("{} capture, points of its native images", f.model)});
    projects.back().clouds.push_back(points_of(f.image));
  }
  for (const ProjectInput& in : projects)
    for (auto [name, threads] : {std::pair{"reference", 0}, std::pair{"fast-1t", 1},
                                 std::pair{"fast", 99}}) {
      const ProjectInput* p = &in;
      const int t = threads;
      benchmark::RegisterBenchmark(fmt::format("project/{}/{}", in.sensor, name).c_str(),
                                   [p, t](benchmark::State& st) { run_project(st, *p, t); })
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
    }

  for (const ProjectInput& in : projects) {
    const ProjectInput* p = &in;
    benchmark::RegisterBenchmark(fmt::format("checks/{}", in.sensor).c_str(),
                                 [p](benchmark::State& st) { run_checks(st, *p); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  }

  // The inputs on disk: the KITTI files as they are, and as binary PCD and .npy images.
  static const FrameSetup setup = default_frame_setup();
  static std::vector<E2eInput> inputs;
  inputs.push_back({"kitti-bin", kitti});
  E2eInput pcd{"pcd", {}}, npy{"npy", {}};
  for (std::size_t i = 0; i < kitti.size(); ++i) {
    auto cloud = read_bin(kitti[i], BinFields::xyzi);
    auto frame = load_frame(kitti[i], setup);
    if (!cloud || !frame) continue;
    const std::string base = fmt::format("{}/{:06d}", scratch_dir().string(), i);
    if (write_pcd(base + ".pcd", *cloud, PcdEncoding::binary)) pcd.paths.push_back(base + ".pcd");
    if (write_npy(base + ".npy", frame->image)) npy.paths.push_back(base + ".npy");
  }
  inputs.push_back(pcd);
  inputs.push_back(npy);

  static std::vector<std::pair<std::string, std::unique_ptr<Scorer>>> scorers;
  if (auto cpu = make_scorer(Backend::cpu)) scorers.emplace_back("cpu", std::move(cpu).value());
  if (auto devices = list_devices(); devices && !devices->empty())
    if (auto vk = make_scorer(Backend::vulkan)) scorers.emplace_back("vulkan", std::move(vk).value());
  static std::vector<RangeImage> images;
  for (const std::string& p : kitti)
    if (auto frame = load_frame(p, setup)) images.push_back(std::move(frame->image));
  for (auto& [backend, scorer] : scorers) {
    Scorer* s = scorer.get();
    benchmark::RegisterBenchmark(fmt::format("e2e/score-only/hdl64/{}", backend).c_str(),
                                 [s](benchmark::State& st) { run_score_only(st, images, setup.metric, *s); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  }
  // The Vulkan path with the projection on the device, beside e2e/kitti-bin/hdl64/vulkan.
  static std::unique_ptr<VulkanScorer> device_scorer;
  if (auto devices = list_devices(); devices && !devices->empty())
    if (auto vk = make_vulkan_scorer({}, VulkanTuning{}); vk && (*vk)->device_info().shader_float64)
      device_scorer = std::move(vk).value();
  if (device_scorer)
    benchmark::RegisterBenchmark("e2e/kitti-bin/hdl64/vulkan/device-projection",
                                 [kitti](benchmark::State& st) {
                                   run_e2e_device(st, kitti, setup, *device_scorer);
                                 })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  for (const E2eInput& in : inputs) {
    if (in.paths.empty()) continue;
    for (auto& [backend, scorer] : scorers)
      for (bool pipelined : {false, true}) {
        const E2eInput* i = &in;
        Scorer* s = scorer.get();
        benchmark::RegisterBenchmark(
            fmt::format("e2e/{}/hdl64/{}{}", in.name, backend, pipelined ? "/pipelined" : "").c_str(),
            [i, s, pipelined](benchmark::State& st) { run_e2e(st, *i, setup, *s, pipelined); })
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
      }
  }
}

}  // namespace lidarq::bench
