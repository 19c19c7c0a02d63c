// The benchmark suite's main (README.md): every case registered once per path, named
// score/<path>/<sensor>/<cell>/<weights>/batch:<B>, its output checked before it is timed, and
// a limit/sgemm case that gives each run its own ceiling.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <ctime>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "bench_frames.hpp"
#include "decode.hpp"
#include "pipeline_cases.hpp"
#include "lidarq/devices.hpp"
#include "lidarq/scorer.hpp"
#include "naive_scorer.hpp"
#include "sgemm_probe.hpp"
#include "verify.hpp"
#include "vulkan/vulkan_scorer.hpp"
#include "vulkan_probes.hpp"

namespace lidarq::bench {
namespace {

constexpr int kBatches[] = {1, 16};
constexpr int kMaxBatch = 16;

struct CellSize {
  int rows, cols;
};
constexpr CellSize kCells[] = {{4, 32}, {8, 64}, {16, 128}};
// The cost-growth sweep, on os128 at batch 1 only (32x256: 2e9 pairs a frame): the cells
// above plus these.
constexpr CellSize kSweepCells[] = {{8, 128}, {16, 64}, {32, 256}};
constexpr const char* kSweepSensor = "os128";

// Per-iteration time above which a slow path is not registered for a case: the naive loop
// (about 1 ns a pair on one core) and the reference (a few ns a pair, in double).
constexpr double kNaiveSecondsPerPair = 1e-9;
constexpr double kNaiveMaxSeconds = 3.0;
constexpr double kReferenceSecondsPerPair = 4e-9;
constexpr double kReferenceMaxSeconds = 0.3;
// A frame is checked against the reference on every cell below this many pairs, else on
// kSampledCells cells (and against the cpu path on every cell).
constexpr double kFullCheckPairs = 8e7;
constexpr int kSampledCells = 12;

// The cell used on `sensor`: the nominal one when its width divides the sensor's columns, else
// the divisor nearest to it (vlp16's 1800 columns take 30, 60 and 120).
CellSize fit_cell(CellSize c, const Sensor& s) {
  if (s.rows % c.rows != 0) return {0, 0};
  int best = 0;
  for (int w = 1; w <= s.cols; ++w)
    if (s.cols % w == 0 && (best == 0 || std::abs(w - c.cols) < std::abs(best - c.cols))) best = w;
  return {c.rows, best};
}

struct Case {
  const Sensor* sensor;
  CellSize cell;
  Weights weights;
  int batch;
  int in_flight = 1;  // frames started before the oldest is collected (Scorer::start)

  MetricConfig config() const {
    MetricConfig c;
    c.cell_rows = cell.rows;
    c.cell_cols = cell.cols;
    c.weights = weights;
    c.gamma_ref = 0.3;  // the multiplier on, as in use
    return c;
  }
  std::string key() const {
    return fmt::format("{}/{}x{}/{}/batch:{}{}", sensor->name, cell.rows, cell.cols,
                       to_string(weights), batch,
                       in_flight > 1 ? fmt::format("/in-flight:{}", in_flight) : "");
  }
};

// Work per frame: what the counters report.
struct FrameCost {
  double pairs = 0;      // sum over cells of n (n - 1)
  double squares = 0;    // sum over cells of n^2
  double cpu_flops = 0;  // what the cpu path issues for the frame (cpu_issued_flops)
};

// The float flops the cpu backend issues for one cell of n valid pixels of p (inverse-square
// weights; src/cpu/README.md): none for n <= 2; a direct pair loop (3 flops an unordered
// pair: the product, its sum, the weight's sum) for cells without a matrix or with
// n^2 <= p^2 / 32; else one strictly-lower TRMM column (p (p - 1) flops) plus its dot (2p),
// and a second such column for the mask unless the k = p - n holes are as few as k^2 <= p^2/32.
// Uniform weights issue no pair flops (closed form).
double cpu_issued_flops(double n, double p) {
  constexpr double kDirectShare = 1.0 / 32.0;  // src/cpu/cpu_scorer.cpp
  constexpr double kMaxMatrixPixels = 4096;    // src/cpu/band_weights.hpp
  if (n <= 2) return 0;
  if (p > kMaxMatrixPixels || n * n <= kDirectShare * p * p) return 1.5 * n * (n - 1);
  const double k = p - n;
  const double columns = k > 0 && k * k > kDirectShare * p * p ? 2 : 1;
  return columns * (p * (p - 1) + 2 * p);
}

struct SensorFrames {
  FramePool pool;
  std::map<std::pair<int, int>, std::vector<FrameCost>> costs;  // by cell size, per frame
};

std::map<std::string, SensorFrames>& frames() {
  static std::map<std::string, SensorFrames> f;
  return f;
}

std::vector<FrameCost> frame_costs(const FramePool& pool, CellSize cell) {
  std::vector<FrameCost> out;
  for (int f = 0; f < pool.distinct; ++f) {
    const RangeImage& im = pool.ring[static_cast<std::size_t>(f)];
    FrameCost cost;
    for (int cu = 0; cu < im.rows() / cell.rows; ++cu)
      for (int cv = 0; cv < im.cols() / cell.cols; ++cv) {
        double n = 0;
        for (int u = cu * cell.rows; u < (cu + 1) * cell.rows; ++u)
          for (int v = cv * cell.cols; v < (cv + 1) * cell.cols; ++v) n += im.range_at(u, v) > 0.0f;
        cost.pairs += n * (n - 1);
        cost.squares += n * n;
        cost.cpu_flops += cpu_issued_flops(n, static_cast<double>(cell.rows) * cell.cols);
      }
    out.push_back(cost);
  }
  return out;
}

double batch_squares(const std::vector<FrameCost>& costs, int batch) {
  double s = 0;
  for (int f = 0; f < batch; ++f) s += costs[static_cast<std::size_t>(f) % costs.size()].squares;
  return s;
}

int hardware_threads() { return std::max(1, static_cast<int>(std::thread::hardware_concurrency())); }

// Float flops per second of Eigen's GEMM on every core: measured at start-up, raised by
// limit/sgemm (which runs first) if it measures more.
double g_sgemm_rate = 0;

// A path: how to build its scorer. Scorers are built on first use and kept, so a Vulkan
// device's start-up is paid once, outside any timing.
struct Path {
  std::string name;
  std::optional<Backend> backend;  // nullopt for the naive loop, which is no backend
  std::function<Result<std::unique_ptr<Scorer>>()> make;
};

Result<Scorer*> scorer_for(const Path& path) {
  static std::map<std::string, std::unique_ptr<Scorer>> scorers;
  auto it = scorers.find(path.name);
  if (it == scorers.end()) {
    auto made = path.make();
    if (!made) return made.error();
    it = scorers.emplace(path.name, std::move(made).value()).first;
  }
  return it->second.get();
}

// The frames scored one at a time through start/collect, up to `depth` in flight: frame k+1
// is uploaded and submitted before frame k is collected.
Result<std::vector<FrameScore>> run_pipelined(Scorer& scorer, std::span<const RangeImage> images,
                                              const MetricConfig& config, int depth) {
  std::vector<FrameScore> out;
  std::deque<Ticket> pending;
  auto collect_oldest = [&]() -> Status {
    auto s = scorer.collect(pending.front());
    pending.pop_front();
    if (!s) return s.error();
    out.push_back(std::move(s).value());
    return {};
  };
  for (const RangeImage& image : images) {
    if (static_cast<int>(pending.size()) == depth) LIDARQ_TRY(collect_oldest());
    auto t = scorer.start(image, config);
    if (!t) return t.error();
    pending.push_back(*t);
  }
  while (!pending.empty()) LIDARQ_TRY(collect_oldest());
  return out;
}

Result<std::vector<FrameScore>> run_path(Scorer& scorer, std::span<const RangeImage> images,
                                         const MetricConfig& config) {
  if (images.size() == 1) {
    auto one = scorer.score(images[0], config);
    if (!one) return one.error();
    return std::vector<FrameScore>{std::move(one).value()};
  }
  return scorer.score_batch(images, config);
}

// The reference and cpu scores of a case's frames, computed once and shared by its paths.
const FrameScore* oracle(Backend backend, const Case& k, int frame) {
  static std::map<std::string, std::unique_ptr<FrameScore>> cache;
  const std::string key = fmt::format("{}/{}/{}", to_string(backend), k.key(), frame);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second.get();
  auto scorer = make_scorer(backend);
  if (!scorer) return nullptr;
  auto s = (*scorer)->score(frames()[k.sensor->name].pool.ring[static_cast<std::size_t>(frame)], k.config());
  if (!s) return nullptr;
  return cache.emplace(key, std::make_unique<FrameScore>(std::move(s).value())).first->second.get();
}

// Empty when the path's output for the case's first batch agrees with the oracles.
std::string verify(const Path& path, Scorer& scorer, const Case& k) {
  if (path.backend == Backend::reference) return {};  // the oracle itself
  const SensorFrames& sf = frames()[k.sensor->name];
  const MetricConfig config = k.config();
  const std::span<const RangeImage> images(sf.pool.ring.data(),
                                           static_cast<std::size_t>(std::max(k.batch, k.in_flight)));
  auto got = k.in_flight > 1 ? run_pipelined(scorer, images, config, k.in_flight)
                             : run_path(scorer, images, config);
  if (!got) return "scoring failed: " + got.error().message;
  const auto& costs = sf.costs.at({k.cell.rows, k.cell.cols});
  // The first frame, and in a batch also the last distinct one (WADS when the data is there).
  std::vector<int> checked = {0};
  if (images.size() > 1) checked.push_back(std::min<int>(static_cast<int>(images.size()), sf.pool.distinct) - 1);
  for (int f : checked) {
    const FrameScore& mine = (*got)[static_cast<std::size_t>(f)];
    std::string m;
    if (costs[static_cast<std::size_t>(f)].pairs <= kFullCheckPairs) {
      const FrameScore* ref = oracle(Backend::reference, k, f);
      m = ref ? compare_frames(mine, *ref) : "reference failed";
    } else {
      m = compare_sampled_cells(sf.pool.ring[static_cast<std::size_t>(f)], config, mine, kSampledCells);
      if (m.empty() && path.backend != Backend::cpu) {
        const FrameScore* cpu = oracle(Backend::cpu, k, f);
        m = cpu ? compare_frames(mine, *cpu) : "cpu failed";
      }
    }
    if (!m.empty()) return fmt::format("frame {} differs from the oracle: {}", f, m);
  }
  return {};
}

void run_case(benchmark::State& state, const Path& path, const Case& k) {
  auto scorer = scorer_for(path);
  if (!scorer) {
    state.SkipWithError(("no scorer: " + scorer.error().message).c_str());
    return;
  }
  static std::map<std::string, std::string> verdicts;  // one check per case and path
  const std::string name = path.name + "/" + k.key();
  if (!verdicts.count(name)) verdicts[name] = verify(path, **scorer, k);
  if (!verdicts[name].empty()) {
    state.SkipWithError(verdicts[name].c_str());
    return;
  }
  const SensorFrames& sf = frames()[k.sensor->name];
  const auto& costs = sf.costs.at({k.cell.rows, k.cell.cols});
  const MetricConfig config = k.config();
  double pairs = 0, squares = 0, cpu_flops = 0, device_ms = 0;
  int first = 0, submissions_timed = 0;
  // dynamic_cast: the Vulkan path's extra accessors (device time, bytes moved).
  auto* vulkan = dynamic_cast<VulkanScorer*>(*scorer);
  timespec cpu0{}, cpu1{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
  const auto start = std::chrono::steady_clock::now();
  // In-flight cases keep frames in flight across iterations: each iteration starts one frame
  // and collects the oldest once `in_flight` are out; the last are collected after the loop.
  std::deque<Ticket> pending;
  auto failed = [&](const Error& e) { state.SkipWithError(e.message.c_str()); };
  for (auto _ : state) {
    bool finished = true;  // a submission finished in this iteration (its device time is new)
    if (k.in_flight > 1) {
      finished = static_cast<int>(pending.size()) == k.in_flight;
      if (finished) {
        auto got = (*scorer)->collect(pending.front());
        pending.pop_front();
        if (!got) {
          failed(got.error());
          break;
        }
        benchmark::DoNotOptimize(got->moran.data());
      }
      auto t = (*scorer)->start(sf.pool.ring[static_cast<std::size_t>(first)], config);
      if (!t) {
        failed(t.error());
        break;
      }
      pending.push_back(*t);
    } else {
      const std::span<const RangeImage> images(sf.pool.ring.data() + first, static_cast<std::size_t>(k.batch));
      auto out = run_path(**scorer, images, config);
      if (!out) {
        failed(out.error());
        break;
      }
      benchmark::DoNotOptimize(out->data());
    }
    if (finished && vulkan && vulkan->last_device_time_ms()) {
      device_ms += *vulkan->last_device_time_ms();  // one submission holds the whole batch
      ++submissions_timed;
    }
    for (int f = 0; f < k.batch; ++f) {
      const FrameCost& c = costs[static_cast<std::size_t>((first + f) % sf.pool.distinct)];
      pairs += c.pairs;
      squares += c.squares;
      cpu_flops += c.cpu_flops;
    }
    first = (first + k.batch) % sf.pool.distinct;
  }
  for (; !pending.empty(); pending.pop_front()) (void)(*scorer)->collect(pending.front());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
  using benchmark::Counter;
  // CPU time of every thread of the process (lavapipe's workers included) per frame: on a
  // machine shared with other jobs, a steadier measure of the work than the wall clock.
  const double cpu_ms = (cpu1.tv_sec - cpu0.tv_sec) * 1e3 + (cpu1.tv_nsec - cpu0.tv_nsec) * 1e-6;
  state.counters["cpu_ms/frame"] = Counter(cpu_ms / k.batch, Counter::kAvgIterations);
  if (vulkan) {
    if (submissions_timed > 0)
      state.counters["device_ms/frame"] = device_ms / submissions_timed / k.batch;
    const TransferBytes bytes = vulkan->last_transfer_bytes();
    state.counters["upload_B/frame"] = static_cast<double>(bytes.upload) / k.batch;
    state.counters["readback_B/frame"] = static_cast<double>(bytes.readback) / k.batch;
  }
  const double pixels = static_cast<double>(k.sensor->rows) * k.sensor->cols * k.batch;
  state.counters["frames/s"] = Counter(k.batch, Counter::kIsIterationInvariantRate);
  state.counters["pixels/s"] = Counter(pixels, Counter::kIsIterationInvariantRate);
  state.counters["pairs/s"] = Counter(pairs, Counter::kIsRate);
  // Shares of the GEMM ceiling (the rate limit/sgemm measured), plain ratios rather than
  // kIsRate counters, which would print them as "/s". "dense_4n2" is 4 n^2 flops a cell at that
  // rate over the time taken: a yardstick of the work, not flops any path issues (the cpu path
  // issues about half, so it can pass 1). "roofline" is the flops the cpu path really issues
  // (cpu_issued_flops) over the time, so only for the cpu path; the Vulkan and naive paths get
  // none, their flops not being counted.
  state.counters["dense_4n2"] = seconds > 0 ? 4.0 * squares / g_sgemm_rate / seconds : 0.0;
  if (path.backend == Backend::cpu && k.weights == Weights::inverse_square)
    state.counters["roofline"] = seconds > 0 ? cpu_flops / g_sgemm_rate / seconds : 0.0;
  state.SetLabel(sf.pool.source);
}

void run_sgemm(benchmark::State& state) {
  SgemmProbe probe;
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) probe.run();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The start-up probe can read low (measured ~1.8x low on a 2-core VM); the ceiling every
  // later case's roofline divides by is the higher of the two, the conservative choice.
  if (seconds > 0)
    g_sgemm_rate = std::max(g_sgemm_rate, probe.flops() * static_cast<double>(state.iterations()) / seconds);
  state.counters["ceiling_gflops"] = g_sgemm_rate / 1e9;
  state.counters["flops"] = benchmark::Counter(probe.flops(), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = probe.threads();
  state.SetLabel(fmt::format("{0}x{0}x{0} float per thread", probe.size()));
}

std::vector<Path> paths() {
  std::vector<Path> out = {
      {"naive", std::nullopt,
       [] { return Result<std::unique_ptr<Scorer>>(make_naive_scorer(1)); }},
      {"naive-mt", std::nullopt,
       [] { return Result<std::unique_ptr<Scorer>>(make_naive_scorer(0)); }},
      {"reference", Backend::reference, [] { return make_scorer(Backend::reference); }},
      {"cpu", Backend::cpu, [] { return make_scorer(Backend::cpu); }},
  };
  auto devices = list_devices();
  if (!devices) {
    fmt::print(stderr, "lidarq_bench: no Vulkan paths: {}\n", devices.error().message);
    return out;
  }
  for (const DeviceInfo& d : *devices) {
    const std::string index = std::to_string(d.index);
    out.push_back({"vulkan:" + index, Backend::vulkan, [index] {
                     ScorerOptions options;
                     options.device = index;
                     return make_scorer(Backend::vulkan, options);
                   }});
  }
  return out;
}

// The cells a sensor is scored with, and whether a cell is only there for the sweep.
std::vector<std::pair<CellSize, bool>> cells_of(const Sensor& s) {
  std::vector<std::pair<CellSize, bool>> out;
  for (CellSize nominal : kCells)
    if (const CellSize c = fit_cell(nominal, s); c.rows != 0) out.push_back({c, false});
  if (s.name == kSweepSensor)
    for (CellSize nominal : kSweepCells)
      if (const CellSize c = fit_cell(nominal, s); c.rows != 0) out.push_back({c, true});
  return out;
}

void register_case(const Path& path, const Case& k) {
  benchmark::RegisterBenchmark(("score/" + path.name + "/" + k.key()).c_str(),
                               [path, k](benchmark::State& st) { run_case(st, path, k); })
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
}

void register_all() {
  for (const Sensor& s : sensors()) {
    SensorFrames& sf = frames()[s.name];
    sf.pool = load_frames(s, kMaxBatch);
    for (auto [cell, sweep] : cells_of(s)) sf.costs[{cell.rows, cell.cols}] = frame_costs(sf.pool, cell);
  }
  benchmark::RegisterBenchmark("limit/sgemm", run_sgemm)->UseRealTime()->Unit(benchmark::kMillisecond);
  register_decode_benchmarks();
  const std::vector<Path> all_paths = paths();
  for (const Sensor& s : sensors())
    for (auto [cell, sweep] : cells_of(s)) {
      for (Weights w : {Weights::inverse_square, Weights::uniform})
        for (int batch : kBatches) {
          if (sweep && (batch != 1 || w != Weights::inverse_square)) continue;
          const Case k{&s, cell, w, batch};
          const double squares = batch_squares(frames()[s.name].costs.at({cell.rows, cell.cols}), batch);
          for (const Path& path : all_paths) {
            if (path.name == "naive" && squares * kNaiveSecondsPerPair > kNaiveMaxSeconds) continue;
            if (path.name == "naive-mt" &&
                squares * kNaiveSecondsPerPair > kNaiveMaxSeconds * hardware_threads())
              continue;
            if (path.backend == Backend::reference && squares * kReferenceSecondsPerPair > kReferenceMaxSeconds)
              continue;
            register_case(path, k);
            // Double buffering: one frame at a time, the next uploaded while this computes.
            if (path.backend == Backend::vulkan && batch == 1 && !sweep &&
                w == Weights::inverse_square)
              register_case(path, Case{&s, cell, w, 1, 2});
          }
        }
    }
  // The fixed costs of each Vulkan device, the cold start on an hdl64 8x64 frame.
  if (auto devices = list_devices()) {
    const MetricConfig config = Case{nullptr, {8, 64}, Weights::inverse_square, 1}.config();
    for (const DeviceInfo& d : *devices)
      register_vulkan_probes(d, frames()["hdl64"].pool.ring[0], config, "hdl64/8x64");
  }
  register_pipeline_cases();
}

}  // namespace
}  // namespace lidarq::bench

int main(int argc, char** argv) {
  using namespace lidarq::bench;
  // A short default: the suite has about 150 cases and CI machines have few cores.
  std::vector<char*> args(argv, argv + argc);
  static char min_time[] = "--benchmark_min_time=0.1";
  bool has_min_time = false;
  for (int i = 1; i < argc; ++i) has_min_time |= std::strncmp(argv[i], "--benchmark_min_time", 20) == 0;
  if (!has_min_time) args.insert(args.begin() + 1, min_time);
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;

  g_sgemm_rate = SgemmProbe().measure(0.3);
  benchmark::AddCustomContext("sgemm_gflops", fmt::format("{:.1f}", g_sgemm_rate / 1e9));
  register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
