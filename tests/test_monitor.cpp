// The online monitor: the debounced state machine on scripted evidence, the pipeline's drop
// policy and thread safety with fake scorers, the fallback from a failing device to the cpu
// backend, the replay tool on a real foggy drive, and steady frames that allocate nothing
// (bench/alloc_counter.cpp counts every thread's operator new and malloc).

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "bench/alloc_counter.hpp"
#include "lidarq/extrinsic.hpp"
#include "lidarq/io.hpp"
#include "lidarq/monitor.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/sync_scorer.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using Kind = FrameEvidence::Kind;
using S = HealthState;
using namespace std::chrono_literals;

FrameEvidence scored(double s) { return {Kind::scored, s}; }
FrameEvidence blocked() { return {Kind::no_returns, 0.0}; }
FrameEvidence corrupt() { return {Kind::non_finite, 0.0}; }
FrameEvidence failed() { return {Kind::failed, 0.0}; }

HealthThresholds thresholds(int d_enter, int d_exit, int nr_enter = 2, int nr_exit = 2) {
  HealthThresholds t;
  t.enter_below = 0.2;
  t.exit_above = 0.3;
  t.enter_frames = d_enter;
  t.exit_frames = d_exit;
  t.no_returns_frames = nr_enter;
  t.returns_frames = nr_exit;
  return t;
}

std::vector<S> run(const HealthThresholds& t, const std::vector<FrameEvidence>& frames) {
  HealthTracker tracker(t);
  std::vector<S> out;
  for (const auto& f : frames) out.push_back(tracker.update(f));
  return out;
}

// ---- The state machine ----

TEST(HealthTracker, StartsUnknownAndTheFirstScoreDecides) {
  EXPECT_EQ(HealthTracker(thresholds(3, 2)).state(), S::unknown);
  EXPECT_EQ(run(thresholds(3, 2), {scored(0.5)}), std::vector<S>{S::nominal});
  EXPECT_EQ(run(thresholds(3, 2), {scored(0.1)}), std::vector<S>{S::degraded});
  // A score between the thresholds is not below T_enter: nominal.
  EXPECT_EQ(run(thresholds(3, 2), {scored(0.25)}), std::vector<S>{S::nominal});
}

TEST(HealthTracker, EntersAfterDEnterLowFramesAndLeavesAfterDExitGoodOnes) {
  const auto states = run(thresholds(3, 2), {scored(0.5), scored(0.1), scored(0.1), scored(0.1),
                                             scored(0.25), scored(0.5), scored(0.25), scored(0.5),
                                             scored(0.5), scored(0.5)});
  // The in-between score (0.25) neither trips nor recovers, and it breaks a recovery streak.
  EXPECT_EQ(states, (std::vector<S>{S::nominal, S::nominal, S::nominal, S::degraded, S::degraded,
                                    S::degraded, S::degraded, S::degraded, S::nominal,
                                    S::nominal}));
}

TEST(HealthTracker, OneOddFrameDoesNotTrip) {
  // A close truck or a power line: isolated low frames, never D_enter in a row.
  const auto states = run(thresholds(3, 2), {scored(0.5), scored(0.05), scored(0.5), scored(0.05),
                                             scored(0.05), scored(0.5), scored(0.19)});
  EXPECT_EQ(states, std::vector<S>(7, S::nominal));
}

TEST(HealthTracker, OneGoodFrameDoesNotRecover) {
  const auto states =
      run(thresholds(1, 3), {scored(0.1), scored(0.9), scored(0.1), scored(0.9), scored(0.9),
                             scored(0.9)});
  EXPECT_EQ(states, (std::vector<S>{S::degraded, S::degraded, S::degraded, S::degraded,
                                    S::degraded, S::nominal}));
}

TEST(HealthTracker, NoReturnsNeedsItsOwnRunAndLeavesThroughDegraded) {
  const auto states =
      run(thresholds(3, 3, 2, 2), {scored(0.5), blocked(), scored(0.5), blocked(), blocked(),
                                   blocked(), scored(0.5), scored(0.5), scored(0.5)});
  EXPECT_EQ(states, (std::vector<S>{S::nominal, S::nominal,  // one empty frame: nothing
                                    S::nominal, S::nominal,
                                    S::no_returns,           // two in a row: blocked
                                    S::no_returns,
                                    S::no_returns,           // one frame with returns: not yet
                                    S::degraded,             // two: left, but not trusted yet
                                    S::nominal}));           // three good frames since: D_exit
}

TEST(HealthTracker, NoReturnsFromUnknownAndFromDegraded) {
  EXPECT_EQ(run(thresholds(3, 3), {blocked(), blocked()}),
            (std::vector<S>{S::unknown, S::no_returns}));
  EXPECT_EQ(run(thresholds(1, 3), {scored(0.1), blocked(), blocked()}),
            (std::vector<S>{S::degraded, S::degraded, S::no_returns}));
}

TEST(HealthTracker, NonFiniteFramesCountAsDegradedEvidence) {
  EXPECT_EQ(run(thresholds(3, 2), {scored(0.5), corrupt(), scored(0.1), corrupt()}),
            (std::vector<S>{S::nominal, S::nominal, S::nominal, S::degraded}));
  // And they break a recovery streak.
  EXPECT_EQ(run(thresholds(1, 2), {scored(0.1), scored(0.5), corrupt(), scored(0.5), scored(0.5)}),
            (std::vector<S>{S::degraded, S::degraded, S::degraded, S::degraded, S::nominal}));
  EXPECT_EQ(run(thresholds(3, 2), {corrupt()}), std::vector<S>{S::degraded});
}

TEST(HealthTracker, AFailedFrameIsAFaultAtOnceAndTheNextScoreDecides) {
  EXPECT_EQ(run(thresholds(3, 5), {scored(0.5), failed(), scored(0.5)}),
            (std::vector<S>{S::nominal, S::fault, S::nominal}));
  EXPECT_EQ(run(thresholds(3, 5), {scored(0.5), failed(), scored(0.1)}),
            (std::vector<S>{S::nominal, S::fault, S::degraded}));
  // The low streak before a fault does not carry over it.
  EXPECT_EQ(run(thresholds(2, 5), {scored(0.5), scored(0.1), failed(), scored(0.5), scored(0.1)}),
            (std::vector<S>{S::nominal, S::nominal, S::fault, S::nominal, S::nominal}));
}

TEST(HealthTracker, ValidateRejectsFlappingAndZeroCounts) {
  EXPECT_TRUE(validate(HealthThresholds{}).ok());
  auto t = thresholds(3, 3);
  t.exit_above = 0.1;
  EXPECT_FALSE(validate(t).ok());
  t = thresholds(0, 3);
  EXPECT_FALSE(validate(t).ok());
  t = thresholds(3, 3, 2, 0);
  EXPECT_FALSE(validate(t).ok());
  t = thresholds(3, 3);
  t.enter_below = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(validate(t).ok());
}

// ---- Fake scorers ----

// One cell of 8x64 pixels: the fake scorers read the scripted result off the image.
ImageGeometry tiny_geometry() {
  ImageGeometry g;
  g.rows = 8;
  g.cols = 64;
  return g;
}
MetricConfig one_cell() {
  MetricConfig c;
  c.cell_rows = 8;
  c.cell_cols = 64;
  return c;
}

// A frame whose scripted score is `s`; NaN scripts non_finite, a negative value no_returns.
RangeImage scripted_frame(double s) {
  RangeImage im = RangeImage::empty(tiny_geometry());
  if (s >= 0 || std::isnan(s)) {
    for (std::size_t i = 0; i < im.range.size(); ++i) im.range[i] = 5.0f + 0.01f * (i % 7);
    im.intensity[0] = static_cast<float>(s);
  }
  return im;
}

// Returns the score scripted into each image; optionally fails its `fail_call`-th call (0-based)
// with `fail_code`, and optionally waits at a gate on its first call. It claims to be whichever
// backend it is made for: the fakes stand in for a device (vulkan) and a fallback.
class ScriptedScorer : public SyncScorer {
 public:
  struct Gate {
    std::mutex m;
    std::condition_variable cv;
    bool entered = false;
    bool open = false;
  };
  explicit ScriptedScorer(Backend backend = Backend::vulkan, int fail_call = -1,
                          Errc fail_code = Errc::device_lost, std::shared_ptr<Gate> gate = {})
      : backend_(backend), fail_call_(fail_call), fail_code_(fail_code),
        gate_(std::move(gate)) {}

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    const int call = calls_++;
    if (gate_ && call == 0) {
      std::unique_lock lk(gate_->m);
      gate_->entered = true;
      gate_->cv.notify_all();
      gate_->cv.wait(lk, [&] { return gate_->open; });
    }
    if (call == fail_call_) return fail(fail_code_, "scripted failure");
    FrameScore f;
    f.grid = grid_shape(config, image.geometry);
    const double s = image.intensity[0];
    if (image.range[0] == 0.0f) {
      f.status = FrameStatus::no_returns;
    } else if (std::isnan(s)) {
      f.status = FrameStatus::non_finite;
    } else {
      f.status = FrameStatus::ok;
      f.score = s;
    }
    return f;
  }
  Backend backend() const override { return backend_; }
  std::string device() const override { return "test"; }

 private:
  Backend backend_;
  int fail_call_;
  Errc fail_code_;
  std::shared_ptr<Gate> gate_;
  int calls_ = 0;
};

MonitorOptions fake_options(ScorerFactory factory = {}) {
  MonitorOptions o;
  o.thresholds = thresholds(2, 2);
  o.setup = FrameSetup{};  // a tiny grid by hand: these tests are about the pipeline
  o.setup.geometry = tiny_geometry();
  o.setup.metric = one_cell();
  o.backend = Backend::vulkan;  // a fake device
  o.fallback_backend = Backend::reference;  // a fake fallback
  o.scorer_factory = factory ? std::move(factory) : [](Backend backend) {
    return Result<std::unique_ptr<Scorer>>(std::make_unique<ScriptedScorer>(backend));
  };
  return o;
}

std::unique_ptr<Monitor> make_monitor(MonitorOptions o) {
  auto m = Monitor::create(std::move(o));
  EXPECT_TRUE(m.ok()) << (m.ok() ? "" : m.error().message);
  return m.ok() ? std::move(m).value() : nullptr;
}

std::vector<MonitorReport> drain(Monitor& m) {
  std::vector<MonitorReport> out;
  while (auto r = m.poll()) out.push_back(std::move(*r));
  return out;
}

// ---- The monitor ----

TEST(Monitor, ReportsTheDebouncedStatePerFrameInOrder) {
  auto o = fake_options();
  o.backpressure = Backpressure::block;  // every frame scored, so the sequence is exact
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  EXPECT_EQ(mon->state(), S::unknown);
  const std::vector<double> script = {0.5, 0.1, 0.5, 0.1, 0.1, 0.5, 0.5, 0.5, -1, -1, 0.5, 0.5};
  for (std::size_t i = 0; i < script.size(); ++i)
    ASSERT_TRUE(mon->submit(scripted_frame(script[i]), 100.0 + 0.1 * i).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), script.size());
  const std::vector<S> expected = {S::nominal,    S::nominal,    S::nominal,  S::nominal,
                                   S::degraded,   S::degraded,   S::nominal,  S::nominal,
                                   S::nominal,  // one empty frame changes nothing
                                   S::no_returns,
                                   // Two frames with returns leave no_returns; both were good,
                                   // which is D_exit here, so straight to nominal.
                                   S::no_returns, S::nominal};
  S previous = S::unknown;
  for (std::size_t i = 0; i < reports.size(); ++i) {
    SCOPED_TRACE(i);
    const auto& r = reports[i];
    EXPECT_EQ(r.sequence, i);
    EXPECT_DOUBLE_EQ(r.timestamp, 100.0 + 0.1 * i);
    EXPECT_EQ(r.state, expected[i]);
    EXPECT_EQ(r.previous, previous);
    EXPECT_EQ(r.state_changed, r.state != previous);
    EXPECT_EQ(r.backend, Backend::vulkan);
    EXPECT_TRUE(r.warning.empty());
    ASSERT_TRUE(r.status.has_value());
    if (script[i] >= 0) {
      EXPECT_EQ(*r.status, FrameStatus::ok);
      EXPECT_NEAR(r.score.value_or(-9), script[i], 1e-6);
    } else {
      EXPECT_EQ(*r.status, FrameStatus::no_returns);
      EXPECT_FALSE(r.score.has_value());
    }
    previous = r.state;
  }
  const auto c = mon->counters();
  EXPECT_EQ(c.submitted, script.size());
  EXPECT_EQ(c.scored, script.size());
  EXPECT_EQ(c.dropped, 0u);
  EXPECT_EQ(c.failed, 0u);
  EXPECT_EQ(mon->state(), S::nominal);
}

TEST(Monitor, ASlowScorerDropsTheOldestWaitingFramesNeverTheNewest) {
  auto gate = std::make_shared<ScriptedScorer::Gate>();
  auto mon = make_monitor(fake_options([gate](Backend name) {
    return Result<std::unique_ptr<Scorer>>(
        std::make_unique<ScriptedScorer>(name, -1, Errc::device_lost, gate));
  }));
  ASSERT_TRUE(mon);
  ASSERT_TRUE(mon->submit(scripted_frame(0.5), 0.0).ok());
  {
    // Frame 0 is inside the scorer, which waits at the gate.
    std::unique_lock lk(gate->m);
    gate->cv.wait(lk, [&] { return gate->entered; });
  }
  constexpr int kFrames = 10;
  for (int i = 1; i < kFrames; ++i) ASSERT_TRUE(mon->submit(scripted_frame(0.5), i).ok());
  {
    std::lock_guard lk(gate->m);
    gate->open = true;
  }
  gate->cv.notify_all();
  mon->close();
  const auto reports = drain(*mon);
  const auto c = mon->counters();
  EXPECT_EQ(c.submitted, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(c.scored + c.dropped, c.submitted);
  EXPECT_EQ(c.scored, reports.size());
  // While frame 0 was scored, at most three others could wait: one in the staged slot, one
  // being projected, one in the mailbox.
  EXPECT_GE(c.dropped, static_cast<uint64_t>(kFrames - 4));
  ASSERT_GE(reports.size(), 2u);
  EXPECT_EQ(reports.front().sequence, 0u);
  EXPECT_EQ(reports.back().sequence, static_cast<uint64_t>(kFrames - 1));  // the newest survives
  for (std::size_t i = 1; i < reports.size(); ++i)
    EXPECT_LT(reports[i - 1].sequence, reports[i].sequence);
  EXPECT_EQ(reports.back().counters.dropped, c.dropped);
}

TEST(Monitor, FallsBackToCpuOnDeviceLossAndRescoresTheFailedFrame) {
  // The primary fails its third frame with device_lost; the fallback is the real cpu backend.
  auto o = fake_options([](Backend name) -> Result<std::unique_ptr<Scorer>> {
    if (name == Backend::vulkan)
      return std::unique_ptr<Scorer>(std::make_unique<ScriptedScorer>(name, 2));
    return make_scorer(name);
  });
  o.fallback_backend = Backend::cpu;
  o.backpressure = Backpressure::block;
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  std::vector<RangeImage> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(scripted_frame(0.5));
  for (const auto& f : frames) ASSERT_TRUE(mon->submit(f, 0.0).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), 5u);

  auto cpu = make_scorer(Backend::cpu);
  ASSERT_TRUE(cpu.ok());
  auto expected = (*cpu)->score(frames[2], one_cell());
  ASSERT_TRUE(expected.ok());
  for (int i = 0; i < 5; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(reports[i].backend, i < 2 ? Backend::vulkan : Backend::cpu);
    EXPECT_NE(reports[i].state, S::fault);
    EXPECT_FALSE(reports[i].error.has_value());
    EXPECT_EQ(reports[i].status, FrameStatus::ok);
  }
  EXPECT_NEAR(reports[2].score.value_or(-9), expected->score.value_or(-8), 1e-9);
  EXPECT_NE(reports[2].warning.find("device_lost"), std::string::npos) << reports[2].warning;
  EXPECT_NE(reports[2].warning.find("cpu"), std::string::npos) << reports[2].warning;
  EXPECT_TRUE(reports[3].warning.empty());
  EXPECT_EQ(mon->counters().fallbacks, 1u);
  EXPECT_EQ(mon->backend(), Backend::cpu);
}

TEST(Monitor, WithoutAFallbackADeviceLossIsAFaultForThatFrameOnly) {
  auto o = fake_options([](Backend name) {
    return Result<std::unique_ptr<Scorer>>(std::make_unique<ScriptedScorer>(name, 1));
  });
  o.fallback_backend.reset();
  o.backpressure = Backpressure::block;
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(mon->submit(scripted_frame(0.5), i).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), 3u);
  EXPECT_EQ(reports[0].state, S::nominal);
  EXPECT_EQ(reports[1].state, S::fault);
  EXPECT_TRUE(reports[1].state_changed);
  ASSERT_TRUE(reports[1].error.has_value());
  EXPECT_EQ(reports[1].error->code, Errc::device_lost);
  EXPECT_FALSE(reports[1].status.has_value());
  EXPECT_FALSE(reports[1].warning.empty());
  EXPECT_EQ(reports[2].state, S::nominal);
  EXPECT_EQ(reports[2].backend, Backend::vulkan);
  EXPECT_EQ(mon->counters().failed, 1u);
  EXPECT_EQ(mon->counters().fallbacks, 0u);
}

TEST(Monitor, AFallbackThatCannotBeMadeIsAFaultAndNamesBothFailures) {
  auto o = fake_options([](Backend name) -> Result<std::unique_ptr<Scorer>> {
    if (name == Backend::vulkan)
      return std::unique_ptr<Scorer>(std::make_unique<ScriptedScorer>(name, 0));
    return fail(Errc::no_device, "no fallback here");
  });
  o.backpressure = Backpressure::block;
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  ASSERT_TRUE(mon->submit(scripted_frame(0.5), 0).ok());
  ASSERT_TRUE(mon->submit(scripted_frame(0.5), 1).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[0].state, S::fault);
  EXPECT_NE(reports[0].warning.find("scripted failure"), std::string::npos) << reports[0].warning;
  EXPECT_NE(reports[0].warning.find("no fallback here"), std::string::npos) << reports[0].warning;
  EXPECT_EQ(reports[1].state, S::nominal);  // the primary works again for the next frame
  EXPECT_EQ(reports[1].backend, Backend::vulkan);
}

TEST(Monitor, InputErrorsDoNotFallBack) {
  // invalid_argument is about the frame, not the device: the cpu backend would fail the same.
  auto o = fake_options([](Backend name) {
    return Result<std::unique_ptr<Scorer>>(
        std::make_unique<ScriptedScorer>(name, 0, Errc::invalid_argument));
  });
  o.backpressure = Backpressure::block;
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  ASSERT_TRUE(mon->submit(scripted_frame(0.5), 0).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].state, S::fault);
  EXPECT_EQ(mon->counters().fallbacks, 0u);
  EXPECT_EQ(mon->backend(), Backend::vulkan);
}

TEST(Monitor, PointCloudsAreProjectedAndProjectionErrorsAreFaults) {
  auto o = fake_options();
  o.backpressure = Backpressure::block;
  o.setup.rows_from = RowsFrom::ring;
  o.setup.rings = RingMapping::bottom_up(8);
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  PointCloud with_rings;
  for (int i = 0; i < 200; ++i) {
    const double az = i * 0.03;
    with_rings.push_back(static_cast<float>(10 * std::cos(az)), static_cast<float>(10 * std::sin(az)),
                         -1.0f, 0.7f);
    with_rings.ring.push_back(static_cast<uint16_t>(i % 8));
  }
  PointCloud without_rings = with_rings;
  without_rings.ring.clear();
  ASSERT_TRUE(mon->submit(with_rings, 0).ok());
  ASSERT_TRUE(mon->submit(without_rings, 1).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), 2u);
  // The fake scorer reads intensity[0] of the projected image: the pixel at row 0, column 0
  // holds no return, so the score is whatever that pixel says; what matters is it was scored.
  EXPECT_TRUE(reports[0].status.has_value());
  EXPECT_NE(reports[0].state, S::fault);
  EXPECT_GT(reports[0].projection.count(), 0);
  EXPECT_EQ(reports[1].state, S::fault);
  ASSERT_TRUE(reports[1].error.has_value());
  EXPECT_NE(reports[1].warning.find("projected"), std::string::npos) << reports[1].warning;
  EXPECT_EQ(reports[1].backend, std::nullopt);
}

TEST(Monitor, RejectsMalformedImagesAndLateFramesAtSubmit) {
  auto mon = make_monitor(fake_options());
  ASSERT_TRUE(mon);
  RangeImage short_image = scripted_frame(0.5);
  short_image.range.pop_back();
  EXPECT_FALSE(mon->submit(short_image, 0).ok());
  RangeImage wrong_cells = RangeImage::empty(ImageGeometry{});  // 64x2048 is fine, but...
  wrong_cells.geometry.cols = 100;  // ...100 columns do not divide into 64-column cells
  wrong_cells.range.resize(static_cast<std::size_t>(wrong_cells.geometry.pixels()));
  wrong_cells.intensity.resize(wrong_cells.range.size());
  EXPECT_FALSE(mon->submit(wrong_cells, 0).ok());
  mon->close();
  EXPECT_FALSE(mon->submit(scripted_frame(0.5), 0).ok());
  EXPECT_EQ(mon->counters().submitted, 0u);
}

TEST(Monitor, CreateRejectsBadOptionsAndAMissingBackend) {
  auto o = fake_options();
  o.thresholds.exit_above = 0.0;
  EXPECT_FALSE(Monitor::create(std::move(o)).ok());
  o = fake_options();
  o.setup.metric.cell_cols = 60;
  EXPECT_FALSE(Monitor::create(std::move(o)).ok());
  o = fake_options([](Backend) -> Result<std::unique_ptr<Scorer>> {
    return fail(Errc::no_device, "nothing here");
  });
  auto m = Monitor::create(std::move(o));
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("nothing here"), std::string::npos);
}

TEST(Monitor, ACallbackReceivesEveryReportInsteadOfTheQueue) {
  std::mutex m;
  std::vector<uint64_t> seen;
  auto o = fake_options();
  o.backpressure = Backpressure::block;
  o.on_report = [&](const MonitorReport& r) {
    std::lock_guard lk(m);
    seen.push_back(r.sequence);
  };
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(mon->submit(scripted_frame(0.5), i).ok());
  mon->close();
  EXPECT_FALSE(mon->poll().has_value());
  std::lock_guard lk(m);
  EXPECT_EQ(seen, (std::vector<uint64_t>{0, 1, 2, 3, 4, 5}));
}

TEST(Monitor, LatencyFieldsArePresentAndConsistent) {
  auto o = fake_options([](Backend name) -> Result<std::unique_ptr<Scorer>> {
    (void)name;
    return make_scorer(Backend::cpu);
  });
  o.backpressure = Backpressure::block;
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  PointCloud cloud;
  for (int i = 0; i < 500; ++i)
    cloud.push_back(static_cast<float>(5 + i % 5), static_cast<float>(i % 13) - 6.0f, -0.5f, 1.0f);
  ASSERT_TRUE(mon->submit(cloud, 0).ok());
  ASSERT_TRUE(mon->submit(scripted_frame(0.5), 1).ok());
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), 2u);
  for (const auto& r : reports) {
    EXPECT_GT(r.scoring.count(), 0);
    // Submit-to-report spans both stages.
    EXPECT_GE(r.latency, r.scoring + r.projection);
  }
  EXPECT_GT(reports[0].projection.count(), 0);   // a cloud is projected
  EXPECT_EQ(reports[1].projection.count(), 0);   // an image is not
  EXPECT_EQ(reports[0].backend, Backend::cpu);
}

TEST(Monitor, OneProducerOneConsumerSmoke) {
  auto mon = make_monitor(fake_options());
  ASSERT_TRUE(mon);
  constexpr int kFrames = 300;
  std::atomic<bool> produced{false};
  std::thread producer([&] {
    for (int i = 0; i < kFrames; ++i) {
      EXPECT_TRUE(mon->submit(scripted_frame(i % 10 < 5 ? 0.5 : 0.1), i).ok());
      if (i % 16 == 0) std::this_thread::yield();
    }
    mon->close();
    produced = true;
  });
  std::vector<MonitorReport> reports;
  std::thread consumer([&] {
    for (;;) {
      const bool done = produced.load();
      if (auto r = mon->wait_for(1ms)) {
        reports.push_back(std::move(*r));
        (void)mon->counters();
        (void)mon->state();
      } else if (done) {
        break;
      }
    }
  });
  producer.join();
  consumer.join();
  const auto c = mon->counters();
  EXPECT_EQ(c.submitted, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(c.scored + c.dropped, c.submitted);
  EXPECT_EQ(c.scored, reports.size());
  ASSERT_FALSE(reports.empty());
  EXPECT_EQ(reports.back().sequence, static_cast<uint64_t>(kFrames - 1));
  for (std::size_t i = 1; i < reports.size(); ++i)
    ASSERT_LT(reports[i - 1].sequence, reports[i].sequence);
}

TEST(Monitor, DestroyingWithFramesInFlightDoesNotHang) {
  auto mon = make_monitor(fake_options());
  ASSERT_TRUE(mon);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(mon->submit(scripted_frame(0.5), i).ok());
  mon.reset();  // joins both threads; the test would time out otherwise
  SUCCEED();
}

// ---- Double buffering: two frames in flight ----

// What a pipelined scorer saw, in order ("start 3", "collect 3"), shared with the test.
struct EventLog {
  std::mutex m;
  std::vector<std::string> events;
  int most_in_flight = 0;
  void add(std::string e) {
    std::lock_guard lk(m);
    events.push_back(std::move(e));
  }
  std::size_t index_of(const std::string& e) {
    std::lock_guard lk(m);
    return static_cast<std::size_t>(std::find(events.begin(), events.end(), e) - events.begin());
  }
};

// Forwards to `inner` and takes up to two frames in flight through start/collect, logging each
// call with the frame's scripted id (intensity[1]); its first start waits at `gate`, so a test
// can stage the next frames before the first one is out.
class PipelinedScorer : public Scorer {
 public:
  PipelinedScorer(std::unique_ptr<Scorer> inner, std::shared_ptr<EventLog> log,
                  std::shared_ptr<ScriptedScorer::Gate> gate, int fail_collect = -1,
                  int fail_start = -1)
      : inner_(std::move(inner)), log_(std::move(log)), gate_(std::move(gate)),
        fail_collect_(fail_collect), fail_start_(fail_start) {}

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    return inner_->score(image, config);
  }
  Result<Ticket> start(const RangeImage& image, const MetricConfig& config) override {
    if (gate_ && starts_ == 0) {
      std::unique_lock lk(gate_->m);
      gate_->entered = true;
      gate_->cv.notify_all();
      gate_->cv.wait(lk, [&] { return gate_->open; });
    }
    if (starts_++ == fail_start_) {
      log_->add("start " + id_of(image) + " failed");
      return fail(Errc::device_lost, "scripted loss at start");
    }
    log_->add("start " + id_of(image));
    ids_.push_back(id_of(image));
    // A host fake is scored at start and its score waits in `host_` (two in flight here,
    // collected in order); a real device scorer is driven directly.
    auto t = inner_->max_in_flight() >= 2 ? inner_->start(image, config)
                                          : host_.push(inner_->score(image, config));
    if (t) {
      std::lock_guard lk(log_->m);
      log_->most_in_flight = std::max(log_->most_in_flight, static_cast<int>(ids_.size()));
    }
    return t;
  }
  Result<FrameScore> collect(Ticket ticket) override {
    const std::string id = ids_.front();
    ids_.erase(ids_.begin());
    log_->add("collect " + id);
    auto r = inner_->max_in_flight() >= 2 ? inner_->collect(ticket) : host_.pop(ticket);
    if (collects_++ == fail_collect_) return fail(Errc::device_lost, "scripted loss at collect");
    return r;
  }
  int max_in_flight() const override { return 2; }
  Backend backend() const override { return inner_->backend(); }
  std::string device() const override { return inner_->device(); }

  static std::string id_of(const RangeImage& im) {
    return std::to_string(static_cast<int>(im.intensity.size() > 1 ? im.intensity[1] : -1));
  }

 private:
  std::unique_ptr<Scorer> inner_;
  std::shared_ptr<EventLog> log_;
  std::shared_ptr<ScriptedScorer::Gate> gate_;
  HostTickets host_{2};
  std::vector<std::string> ids_;
  int fail_collect_, fail_start_;
  int starts_ = 0, collects_ = 0;
};

// Submits frame 0, waits until its start() is held at the gate, then submits 1..3 (under
// Backpressure::block, frame 3's submit returns only once frame 1 is staged) and opens the
// gate: frame 1 is then waiting when frame 0 has been started.
void submit_with_frame_one_staged(Monitor& mon, const std::vector<RangeImage>& frames,
                                  ScriptedScorer::Gate& gate) {
  ASSERT_GE(frames.size(), 4u);
  ASSERT_TRUE(mon.submit(frames[0], 0.0).ok());
  {
    std::unique_lock lk(gate.m);
    gate.cv.wait(lk, [&] { return gate.entered; });
  }
  for (std::size_t i = 1; i < 4; ++i) ASSERT_TRUE(mon.submit(frames[i], 0.1 * i).ok());
  {
    std::lock_guard lk(gate.m);
    gate.open = true;
  }
  gate.cv.notify_all();
  for (std::size_t i = 4; i < frames.size(); ++i) ASSERT_TRUE(mon.submit(frames[i], 0.1 * i).ok());
}

// A monitor of `o` fed `frames` that way, closed, and every report it gave (none if it could
// not be made).
std::vector<MonitorReport> run_with_frame_one_staged(MonitorOptions o,
                                                     const std::vector<RangeImage>& frames,
                                                     ScriptedScorer::Gate& gate) {
  auto mon = make_monitor(std::move(o));
  if (!mon) return {};
  submit_with_frame_one_staged(*mon, frames, gate);
  mon->close();
  auto reports = drain(*mon);
  EXPECT_EQ(reports.size(), frames.size());
  return reports;
}

RangeImage numbered(RangeImage im, int id) {
  im.intensity[1] = static_cast<float>(id);
  return im;
}

TEST(Monitor, StartsTheNextFrameBeforeCollectingThisOne) {
  auto log = std::make_shared<EventLog>();
  auto gate = std::make_shared<ScriptedScorer::Gate>();
  auto o = fake_options([log, gate](Backend name) -> Result<std::unique_ptr<Scorer>> {
    return std::unique_ptr<Scorer>(
        std::make_unique<PipelinedScorer>(std::make_unique<ScriptedScorer>(name), log, gate));
  });
  o.backpressure = Backpressure::block;
  std::vector<RangeImage> frames;
  for (int i = 0; i < 8; ++i) frames.push_back(numbered(scripted_frame(0.1 + 0.1 * (i % 5)), i));
  const auto reports = run_with_frame_one_staged(std::move(o), frames, *gate);
  ASSERT_EQ(reports.size(), frames.size());
  for (std::size_t i = 0; i < reports.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(reports[i].sequence, i);
    EXPECT_NEAR(reports[i].score.value_or(-9), 0.1 + 0.1 * (i % 5), 1e-6);
    EXPECT_TRUE(reports[i].warning.empty()) << reports[i].warning;
  }
  // Frame 1 went to the device while frame 0 was still on it, and never more than two.
  EXPECT_LT(log->index_of("start 1"), log->index_of("collect 0"));
  EXPECT_EQ(log->most_in_flight, 2);
  for (int i = 0; i < 8; ++i)
    EXPECT_LT(log->index_of("start " + std::to_string(i)),
              log->index_of("collect " + std::to_string(i)));
}

// The device fails while two frames are in flight: both are rescored on the fallback, in
// order, with one switch; nothing is a fault.
TEST(Monitor, ADeviceLossWithTwoFramesInFlightRescoresBoth) {
  auto log = std::make_shared<EventLog>();
  auto gate = std::make_shared<ScriptedScorer::Gate>();
  auto o = fake_options([log, gate](Backend name) -> Result<std::unique_ptr<Scorer>> {
    if (name == Backend::cpu) return make_scorer(Backend::cpu);
    return std::unique_ptr<Scorer>(std::make_unique<PipelinedScorer>(
        std::make_unique<ScriptedScorer>(name), log, gate, /*fail_collect=*/0));
  });
  o.fallback_backend = Backend::cpu;
  o.backpressure = Backpressure::block;
  std::vector<RangeImage> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(numbered(scripted_frame(0.5), i));
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  submit_with_frame_one_staged(*mon, frames, *gate);
  mon->close();
  const auto reports = drain(*mon);
  ASSERT_EQ(reports.size(), frames.size());
  auto cpu = make_scorer(Backend::cpu);
  ASSERT_TRUE(cpu.ok());
  for (std::size_t i = 0; i < reports.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(reports[i].sequence, i);
    EXPECT_EQ(reports[i].backend, Backend::cpu);
    EXPECT_NE(reports[i].state, S::fault);
    auto want = (*cpu)->score(frames[i], one_cell());
    ASSERT_TRUE(want.ok() && want->score);
    EXPECT_NEAR(reports[i].score.value_or(-9), *want->score, 1e-9);
  }
  EXPECT_LT(log->index_of("start 1"), log->index_of("collect 0"));
  EXPECT_NE(reports[0].warning.find("device_lost"), std::string::npos) << reports[0].warning;
  EXPECT_NE(reports[1].warning.find("rescored on cpu"), std::string::npos) << reports[1].warning;
  EXPECT_EQ(mon->counters().fallbacks, 1u);
  EXPECT_EQ(mon->backend(), Backend::cpu);
}

// The device fails at the start of frame 1 while frame 0 is in flight: frame 1 is scored on
// the fallback at once, frame 0 (a ticket of the failed scorer) is rescored there too, and
// the reports keep their order.
TEST(Monitor, ADeviceLossAtStartWithAFrameInFlightRescoresIt) {
  auto log = std::make_shared<EventLog>();
  auto gate = std::make_shared<ScriptedScorer::Gate>();
  auto o = fake_options([log, gate](Backend name) -> Result<std::unique_ptr<Scorer>> {
    if (name == Backend::cpu) return make_scorer(Backend::cpu);
    return std::unique_ptr<Scorer>(std::make_unique<PipelinedScorer>(
        std::make_unique<ScriptedScorer>(name), log, gate, /*fail_collect=*/-1,
        /*fail_start=*/1));
  });
  o.fallback_backend = Backend::cpu;
  o.backpressure = Backpressure::block;
  std::vector<RangeImage> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(numbered(scripted_frame(0.5), i));
  const auto reports = run_with_frame_one_staged(std::move(o), frames, *gate);
  ASSERT_EQ(reports.size(), frames.size());
  for (std::size_t i = 0; i < reports.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(reports[i].sequence, i);
    EXPECT_EQ(reports[i].backend, Backend::cpu);
    EXPECT_NE(reports[i].state, S::fault);
    EXPECT_FALSE(reports[i].error.has_value());
  }
  EXPECT_LT(log->index_of("start 1 failed"), log->events.size()) << "frame 1 never failed";
  EXPECT_EQ(log->index_of("collect 0"), log->events.size()) << "collected on a failed scorer";
  EXPECT_NE(reports[0].warning.find("rescored on cpu"), std::string::npos) << reports[0].warning;
  EXPECT_NE(reports[1].warning.find("device_lost"), std::string::npos) << reports[1].warning;
}

// The same on the real Vulkan scorer (lavapipe in CI) under the validation layer: KITTI
// frames, two in flight, every report equal to the reference score.
TEST(Monitor, VulkanWithTwoFramesInFlightMatchesTheReference) {
  LIDARQ_REQUIRE_DATA();
  auto validation = std::make_shared<ValidationLog>();
  {
    auto log = std::make_shared<EventLog>();
    auto gate = std::make_shared<ScriptedScorer::Gate>();
    MonitorOptions o;
    o.thresholds = thresholds(2, 2);
    o.setup.geometry.rows = 64;
    o.setup.geometry.cols = 2048;
    o.setup.geometry.row_elevation_deg.clear();  // uniform rows, as this test was written for
    o.setup.metric.cell_rows = 8;
    o.setup.metric.cell_cols = 64;
    o.backend = Backend::vulkan;
    o.fallback_backend.reset();  // a failure must show, not be hidden by the cpu
    o.backpressure = Backpressure::block;
    o.scorer_factory = [log, gate, validation](Backend name)
        -> Result<std::unique_ptr<Scorer>> {
      ScorerOptions so;
      so.validation = validation;
      auto inner = make_scorer(name, so);
      if (!inner) return inner.error();
      return std::unique_ptr<Scorer>(
          std::make_unique<PipelinedScorer>(std::move(inner).value(), log, gate));
    };
    std::vector<RangeImage> frames;
    for (const char* f : {"000000", "000001", "000002", "000003", "000004", "000005"}) {
      auto cloud = read_bin(test::data_path(std::string("kitti_hdl64/") + f + ".bin"),
                            BinFields::xyzi);
      ASSERT_TRUE(cloud.ok()) << cloud.error().message;
      auto image = project(*cloud, o.setup.geometry);
      ASSERT_TRUE(image.ok());
      // The id rides in pixel 1's intensity only if pixel 1 has no return; else keep order.
      frames.push_back(std::move(image).value());
    }
    for (int i = 0; i < 6; ++i) {
      frames[static_cast<std::size_t>(i)].range[1] = 0.0f;  // a no-return pixel carries the id
      frames[static_cast<std::size_t>(i)] = numbered(frames[static_cast<std::size_t>(i)], i);
    }
    const MetricConfig metric = o.setup.metric;
    const auto reports = run_with_frame_one_staged(std::move(o), frames, *gate);
    ASSERT_EQ(reports.size(), frames.size());
    for (std::size_t i = 0; i < reports.size(); ++i) {
      SCOPED_TRACE(i);
      ASSERT_FALSE(reports[i].error.has_value()) << reports[i].error->message;
      EXPECT_EQ(reports[i].backend, Backend::vulkan);
      auto want = make_reference_scorer()->score(frames[i], metric);
      ASSERT_TRUE(want.ok() && want->score);
      EXPECT_NEAR(reports[i].score.value_or(-9), *want->score, 1e-5);
    }
    EXPECT_LT(log->index_of("start 1"), log->index_of("collect 0"));
    EXPECT_EQ(log->most_in_flight, 2);
  }
  test::expect_no_validation_messages(*validation);
}

// ---- The replay tool ----

test::CommandResult run_replay(const std::string& args) {
  return test::run_tool("lidarq-monitor-replay", args);
}

TEST(MonitorReplay, ReplaysTheRadiateFogDrive) {
  LIDARQ_REQUIRE_DATA();
  const auto r = run_replay("'" + test::data_path("radiate_fog_hdl32") +
                            "' --sensor hdl32 --rows-from ring --backend cpu --as-fast-as-possible --verbose");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("frames: 21 submitted, 21 scored, 0 dropped, 0 failed, 0 unreadable"),
            std::string::npos)
      << r.out;
  // The first frame leaves unknown, at the first frame's recorded time.
  EXPECT_NE(r.out.find("state unknown -> "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("at frame 000018 t=1574859771.701"), std::string::npos) << r.out;
  // One line per frame with --verbose, each from the cpu backend.
  int lines = 0;
  for (std::size_t p = r.out.find("\nframe "); p != std::string::npos; p = r.out.find("\nframe ", p + 1))
    ++lines;
  if (r.out.rfind("frame ", 0) == 0) ++lines;
  EXPECT_EQ(lines, 21) << r.out;
  EXPECT_NE(r.out.find("frame 000038 "), std::string::npos);
}

TEST(MonitorReplay, StricterThresholdsTurnTheFogDriveDegraded) {
  LIDARQ_REQUIRE_DATA();
  // Every RADIATE fog frame scores below 0.7 (cpu backend): with T_enter 0.7 the first frame
  // decides degraded and the drive never recovers.
  const auto r = run_replay("'" + test::data_path("radiate_fog_hdl32") +
                            "' --sensor hdl32 --rows-from ring --backend cpu --as-fast-as-possible "
                            "--enter-below 0.7 "
                            "--exit-above 0.8");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("state unknown -> degraded at frame 000018"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("final state: degraded"), std::string::npos) << r.out;
}

// The score= values of --verbose lines, in order.
std::vector<std::string> verbose_scores(const std::string& out) {
  std::vector<std::string> scores;
  for (std::size_t p = out.find(" score="); p != std::string::npos; p = out.find(" score=", p + 1))
    if (out.rfind("frame ", p) != std::string::npos && out.find(" state=", p) < out.find('\n', p))
      scores.push_back(out.substr(p + 7, out.find(' ', p + 7) - p - 7));
  return scores;
}

TEST(MonitorReplay, ReplaysTheConfigThatCalibrateWrites) {
  LIDARQ_REQUIRE_DATA();
  namespace fs = std::filesystem;
  const std::string drive = "'" + test::data_path("radiate_fog_hdl32") + "'";
  const std::string frames = test::data_path("radiate_fog_hdl32/velo_lidar");
  const std::string config = (fs::path(test::temp_dir()) / "replay_calibrated.toml").string();
  auto c = test::run_cli("calibrate --sensor hdl32 --rows-from ring --fpr none --out '" + config + "' '" +
                         frames + "/000020.csv' '" + frames + "/000021.csv'");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  std::ifstream in(config);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto found = text.find("\ngamma-ref = ");
  const auto at = found == std::string::npos ? found : found + 1;
  ASSERT_NE(at, std::string::npos) << text;
  const std::string gamma = text.substr(at + 12, text.find('\n', at) - at - 12);

  const std::string common = " --backend cpu --as-fast-as-possible --verbose";
  const auto from_file = run_replay(drive + " --config '" + config + "'" + common);
  ASSERT_EQ(from_file.exit_code, 0) << from_file.out << from_file.err;
  const auto by_flags =
      run_replay(drive + " --sensor hdl32 --rows-from ring --gamma-ref " + gamma + common);
  ASSERT_EQ(by_flags.exit_code, 0) << by_flags.err;
  const auto plain = run_replay(drive + " --sensor hdl32 --rows-from ring" + common);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const auto scores = verbose_scores(from_file.out);
  EXPECT_EQ(scores.size(), 21u) << from_file.out;
  EXPECT_EQ(scores, verbose_scores(by_flags.out));
  EXPECT_NE(scores, verbose_scores(plain.out));  // the multiplier is on from the file

  // The file's other keys are the replay's own options; unknown ones name the file and key.
  const std::string bad = (fs::path(test::temp_dir()) / "replay_bad.toml").string();
  std::ofstream(bad) << "sensor = \"hdl32\"\nenter-below = 0.5\nexit-above = 0.4\n";
  auto r = run_replay(drive + " --config '" + bad + "'" + common);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("exit threshold"), std::string::npos) << r.err;
  std::ofstream(bad, std::ios::trunc) << "sensr = \"hdl32\"\n";
  r = run_replay(drive + " --config '" + bad + "'" + common);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad + ": unknown key 'sensr'"), std::string::npos) << r.err;
}

TEST(MonitorReplay, BadInputIsOneLineAndANonZeroExit) {
  auto r = run_replay("/nonexistent/drive");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/nonexistent/drive: not a directory"), std::string::npos) << r.err;

  namespace fs = std::filesystem;
  const fs::path dir = fs::path(test::temp_dir()) / "bad_drive";
  fs::create_directories(dir);
  std::ofstream(dir / "000001.csv") << "1,2,3,4,5\n";
  std::ofstream(dir / "000002.csv") << "1,2,3,4,5\nfoo,bar,baz,qux\n";
  r = run_replay("'" + dir.string() + "' --backend cpu --as-fast-as-possible");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("000002.csv"), std::string::npos) << r.err;
  // The good frame is still scored and reported.
  EXPECT_NE(r.out.find("1 submitted, 1 scored, 0 dropped, 0 failed, 1 unreadable"),
            std::string::npos)
      << r.out;

  r = run_replay("'" + dir.string() + "' --enter-below 0.5 --exit-above 0.4");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("exit threshold"), std::string::npos) << r.err;
}

// A frame the monitor refuses (its grid does not fit the cells) takes no sequence number, so
// the report of the next frame is printed under that frame's own name.
TEST(MonitorReplay, AFrameTheMonitorRefusesDoesNotShiftTheNames) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(test::temp_dir()) / "refused_frame_drive";
  fs::create_directories(dir);
  ASSERT_TRUE(write_npy((dir / "a_bad.npy").string(), test::random_image(30, 2048, 1)).ok());
  ASSERT_TRUE(write_npy((dir / "b_good.npy").string(), test::random_image(64, 2048, 2)).ok());
  auto r = run_replay("'" + dir.string() + "' --backend cpu --as-fast-as-possible --verbose");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("a_bad.npy"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("frame b_good "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("frame a_bad "), std::string::npos) << r.out;
}

}  // namespace
}  // namespace lidarq

namespace lidarq {
namespace {

// `cloud` without the points of sector 1 (azimuth -22.5..22.5 deg, straight ahead), as a
// blocked window there leaves it.
PointCloud without_sector_one(const PointCloud& cloud) {
  PointCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double az = std::atan2(cloud.y[i], cloud.x[i]) * 180.0 / 3.14159265358979323846;
    if (std::abs(az) > 22.5) out.push_back(cloud.x[i], cloud.y[i], cloud.z[i], cloud.intensity[i]);
  }
  return out;
}

// The Monitor's reports carry the input checks and where the trouble is, computed by the same
// library code as the records: on a real KITTI frame, nothing stands out; with the points of
// sector 1 (azimuth -22.5..22.5 deg, straight ahead) taken away the phrase names that sector as
// blocked; with every intensity the same the report warns of it.
TEST(Monitor, ReportsSayWhereTheTroubleIsAndWhatIsWrongWithTheInput) {
  LIDARQ_REQUIRE_DATA();
  auto frame = read_frame(test::data_path("kitti_hdl64/000000.bin"));
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  const PointCloud clean = std::get<PointCloud>(*frame);
  const PointCloud blocked = without_sector_one(clean);
  PointCloud constant = clean;
  std::fill(constant.intensity.begin(), constant.intensity.end(), 0.5f);

  MonitorOptions o;
  o.backend = Backend::cpu;
  o.backpressure = Backpressure::block;
  auto mon = Monitor::create(std::move(o));
  ASSERT_TRUE(mon.ok()) << mon.error().message;
  ASSERT_TRUE((*mon)->submit(clean, 0.0).ok());
  ASSERT_TRUE((*mon)->submit(blocked, 0.1).ok());
  ASSERT_TRUE((*mon)->submit(constant, 0.2).ok());
  (*mon)->close();
  std::vector<MonitorReport> reports;
  while (auto r = (*mon)->poll()) reports.push_back(std::move(*r));
  ASSERT_EQ(reports.size(), 3u);
  auto kinds = [](const MonitorReport& r) {
    std::vector<std::string> k;
    for (const auto& w : r.warnings) k.push_back(w.kind);
    return k;
  };
  EXPECT_EQ(reports[0].trouble, "") << reports[0].trouble;
  EXPECT_TRUE(reports[0].warnings.empty());
  EXPECT_NE(reports[1].trouble.find("no returns in sector 1 (blocked window?)"), std::string::npos)
      << reports[1].trouble;
  const auto k2 = kinds(reports[2]);
  EXPECT_NE(std::find(k2.begin(), k2.end(), "constant_intensity"), k2.end());
}

// MonitorOptions::verdicts judges every report by its rule, as score's records are judged:
// a frame's verdict follows its own score against the rule's thresholds, a frame without
// returns is STALE, and a monitor without a rule gives no verdicts.
TEST(Monitor, VerdictsJudgeEachReportByTheRule) {
  LIDARQ_REQUIRE_DATA();
  auto frame = read_frame(test::data_path("kitti_hdl64/000000.bin"));
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  const PointCloud clean = std::get<PointCloud>(*frame);
  const PointCloud nothing;  // no returns at all
  auto run = [&](std::optional<VerdictRule> rule) {
    MonitorOptions o;
    o.backend = Backend::cpu;
    o.backpressure = Backpressure::block;
    o.verdicts = std::move(rule);
    auto mon = Monitor::create(std::move(o));
    EXPECT_TRUE(mon.ok()) << mon.error().message;
    std::vector<MonitorReport> reports;
    if (!mon.ok()) return reports;
    EXPECT_TRUE((*mon)->submit(clean, 0.0).ok());
    EXPECT_TRUE((*mon)->submit(nothing, 0.1).ok());
    (*mon)->close();
    while (auto r = (*mon)->poll()) reports.push_back(std::move(*r));
    return reports;
  };
  const auto plain = run(std::nullopt);
  ASSERT_EQ(plain.size(), 2u);
  ASSERT_TRUE(plain[0].score);
  EXPECT_FALSE(plain[0].verdict);
  const double s = *plain[0].score;
  // ERROR below s - 0.1, WARN below s + 0.01: the clean frame is WARN, not anomalous.
  const auto warned = run(VerdictRule{s - 0.1, s + 0.01, std::nullopt});
  ASSERT_EQ(warned.size(), 2u);
  ASSERT_TRUE(warned[0].verdict);
  EXPECT_EQ(warned[0].verdict->level, DiagnosticLevel::warn);
  EXPECT_EQ(warned[0].verdict->anomalous, false);
  EXPECT_EQ(warned[0].verdict->threshold, s - 0.1);
  ASSERT_TRUE(warned[1].verdict);
  EXPECT_EQ(warned[1].verdict->level, DiagnosticLevel::stale);
  EXPECT_FALSE(warned[1].verdict->anomalous);
  // ERROR below s + 0.01: the same frame is anomalous; below s - 0.1 alone it is OK.
  const auto failed = run(VerdictRule{s + 0.01, std::nullopt, std::nullopt});
  ASSERT_TRUE(failed[0].verdict);
  EXPECT_EQ(failed[0].verdict->level, DiagnosticLevel::error);
  EXPECT_EQ(failed[0].verdict->anomalous, true);
  const auto fine = run(VerdictRule{s - 0.1, std::nullopt, std::nullopt});
  ASSERT_TRUE(fine[0].verdict);
  EXPECT_EQ(fine[0].verdict->level, DiagnosticLevel::ok);
}

// ---- Steady frames allocate nothing ----

// The process's operator new calls and, outside a sanitizer build, its malloc calls: every
// thread's (the producer's, the monitor's staging and scoring threads, the cpu scorer's pool).
struct Allocations {
  uint64_t news = 0;
  std::optional<uint64_t> mallocs;
};
Allocations allocations_now() { return {bench::allocation_count(), bench::heap_allocation_count()}; }
Allocations operator-(const Allocations& a, const Allocations& b) {
  Allocations d{a.news - b.news, std::nullopt};
  if (a.mallocs && b.mallocs) d.mallocs = *a.mallocs - *b.mallocs;
  return d;
}

constexpr int kWarmFrames = 8;     // every recycled buffer has seen each kind of frame
constexpr int kSteadyFrames = 20;  // counted

// What a report says, for comparing the two APIs' reports (latencies and counters aside).
std::string said(const MonitorReport& r) {
  std::string out = std::to_string(r.sequence) + " " + to_string(r.state) + " " +
                    to_string(r.previous) + " " + std::to_string(r.state_changed) + " " +
                    (r.status ? std::to_string(static_cast<int>(*r.status)) : "-") + " " +
                    (r.score ? std::to_string(*r.score) : "-") + " " +
                    (r.backend ? to_string(*r.backend) : "-") + " " + r.device + " [" +
                    r.warning + "] [" + r.trouble + "]";
  for (const auto& w : r.warnings) out += " " + w.kind + ":" + w.message;
  if (r.error) out += " error:" + r.error->message;
  if (r.verdict)
    out += " verdict:" + std::to_string(static_cast<int>(r.verdict->level)) + "," +
           std::to_string(r.verdict->anomalous.value_or(false));
  return out;
}

// A cpu monitor under Backpressure::block, judging frames by a rule, as a vehicle runs one.
std::unique_ptr<Monitor> cpu_monitor(const FrameSetup& setup) {
  MonitorOptions o;
  o.setup = setup;
  o.backend = Backend::cpu;
  o.backpressure = Backpressure::block;
  o.verdicts = VerdictRule{0.45, 0.5, std::nullopt};
  return make_monitor(std::move(o));
}

// Feeds kWarmFrames + kSteadyFrames frames (frame i is frames[i % size]) to a cpu monitor as
// a real-time producer does, each frame's report taken before the next frame comes, through
// the allocation-free API: the next frame filled into the cloud (or image) take_spare gives
// back, the report polled into one kept across frames. Returns the allocations of the steady
// frames; `reports` gets what each report said.
template <class Frame>
Allocations steady_allocations(const std::vector<Frame>& frames, std::vector<std::string>& reports,
                               const FrameSetup& setup = default_frame_setup()) {
  auto mon = cpu_monitor(setup);
  if (!mon) return {UINT64_MAX, std::nullopt};
  Frame next;
  MonitorReport report;
  Allocations before = allocations_now();
  for (int i = 0; i < kWarmFrames + kSteadyFrames; ++i) {
    if (i == kWarmFrames) before = allocations_now();
    mon->take_spare(next);  // false for the first frames: `next` is then filled anew
    next = frames[static_cast<std::size_t>(i) % frames.size()];  // into the memory it has
    EXPECT_TRUE(mon->submit(std::move(next), 0.1 * i).ok());
    EXPECT_TRUE(mon->wait_for_into(report, 60s)) << "frame " << i;
    if (i >= kWarmFrames) {
      // Outside the count: what the report said, for the comparison with poll().
      const Allocations paused = allocations_now();
      reports.push_back(said(report));
      const Allocations resumed = allocations_now();
      before.news += resumed.news - paused.news;
      if (before.mallocs) *before.mallocs += *resumed.mallocs - *paused.mallocs;
    }
  }
  const Allocations steady = allocations_now() - before;
  mon->close();
  EXPECT_FALSE(mon->poll_into(report));
  return steady;
}

// The same frames through submit of a copy and poll(): what the reports say, from frame
// kWarmFrames on, and the allocations of those frames (the copies made before counting).
template <class Frame>
Allocations allocating_api(const std::vector<Frame>& frames, std::vector<std::string>& reports,
                           const FrameSetup& setup = default_frame_setup()) {
  auto mon = cpu_monitor(setup);
  if (!mon) return {UINT64_MAX, std::nullopt};
  std::vector<Frame> copies;
  for (int i = 0; i < kWarmFrames + kSteadyFrames; ++i)
    copies.push_back(frames[static_cast<std::size_t>(i) % frames.size()]);
  std::vector<MonitorReport> taken;
  taken.reserve(copies.size());
  Allocations before = allocations_now();
  for (int i = 0; i < kWarmFrames + kSteadyFrames; ++i) {
    if (i == kWarmFrames) before = allocations_now();
    EXPECT_TRUE(mon->submit(std::move(copies[static_cast<std::size_t>(i)]), 0.1 * i).ok());
    auto r = mon->wait_for(60s);
    EXPECT_TRUE(r) << "frame " << i;
    if (r) taken.push_back(std::move(*r));
  }
  const Allocations steady = allocations_now() - before;
  mon->close();
  for (std::size_t i = kWarmFrames; i < taken.size(); ++i) reports.push_back(said(taken[i]));
  return steady;
}

void expect_no_steady_allocations(const Allocations& steady, const char* what) {
  std::printf("%s: %llu operator new, %s malloc calls in %d steady frames\n", what,
              static_cast<unsigned long long>(steady.news),
              steady.mallocs ? std::to_string(*steady.mallocs).c_str() : "(not counted)",
              kSteadyFrames);
  EXPECT_EQ(steady.news, 0u) << what << ": operator new calls in " << kSteadyFrames << " frames";
  if (steady.mallocs)
    EXPECT_EQ(*steady.mallocs, 0u) << what << ": malloc calls in " << kSteadyFrames << " frames";
}

// The on-vehicle path: a real KITTI frame and the same frame with sector 1's points taken
// away (a trouble phrase, "no returns in sector 1 ..."), alternately, projected, checked,
// scored on the cpu backend, judged and debounced: after the warm-up no thread allocates, and
// the reports say what poll()'s reports say.
TEST(MonitorSteadyState, CloudsThroughTakeSpareAndPollIntoAllocateNothing) {
  LIDARQ_REQUIRE_DATA();
  auto frame = read_frame(test::data_path("kitti_hdl64/000000.bin"));
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  const PointCloud clean = std::get<PointCloud>(*frame);
  const PointCloud blocked = without_sector_one(clean);
  const std::vector<PointCloud> frames = {clean, blocked};
  std::vector<std::string> recycled, allocated;
  const Allocations steady = steady_allocations(frames, recycled);
  const Allocations old_api = allocating_api(frames, allocated);
  std::printf("submit(copy) + wait_for: %llu operator new calls in %d steady frames\n",
              static_cast<unsigned long long>(old_api.news), kSteadyFrames);
  expect_no_steady_allocations(steady, "KITTI clouds, take_spare + wait_for_into");
  ASSERT_EQ(recycled.size(), static_cast<std::size_t>(kSteadyFrames));
  EXPECT_EQ(recycled, allocated);
  EXPECT_NE(recycled[1].find("no returns in sector 1"), std::string::npos) << recycled[1];
}

// Points stored in a vehicle frame, moved into the sensor's before projection (--extrinsic:
// the sensor yawed 5 degrees): moved in the staging thread's own cloud, with no new one.
TEST(MonitorSteadyState, CloudsMovedByAnExtrinsicAllocateNothing) {
  LIDARQ_REQUIRE_DATA();
  auto frame = read_frame(test::data_path("kitti_hdl64/000000.bin"));
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  const PointCloud clean = std::get<PointCloud>(*frame);
  FrameSetup setup = default_frame_setup();
  setup.extrinsic = parse_extrinsic("0 0 0 0 0 5");
  ASSERT_TRUE(setup.extrinsic);
  const std::vector<PointCloud> frames = {clean, without_sector_one(clean)};
  std::vector<std::string> recycled, allocated;
  const Allocations steady = steady_allocations(frames, recycled, setup);
  allocating_api(frames, allocated, setup);
  expect_no_steady_allocations(steady, "KITTI clouds with an extrinsic, take_spare + wait_for_into");
  EXPECT_EQ(recycled, allocated);
}

// Range images submitted as they are (a capture's), synthetic: no data needed.
TEST(MonitorSteadyState, ImagesThroughTakeSpareAndPollIntoAllocateNothing) {
  const ImageGeometry g = default_frame_setup().geometry;
  std::vector<RangeImage> frames;
  for (unsigned seed : {1u, 2u, 3u}) {
    RangeImage im = test::random_image(g.rows, g.cols, seed, /*hole_every=*/7);
    im.geometry = g;
    frames.push_back(std::move(im));
  }
  std::vector<std::string> recycled, allocated;
  const Allocations steady = steady_allocations(frames, recycled);
  allocating_api(frames, allocated);
  expect_no_steady_allocations(steady, "random images, take_spare + wait_for_into");
  EXPECT_EQ(recycled, allocated);
}

// poll_into and wait_for_into take the reports in order, as poll() does, and say when there
// is none; take_spare says when it has nothing, and then leaves the cloud alone.
TEST(MonitorSteadyState, PollIntoTakesReportsInOrderAndTakeSpareSaysWhenItHasNone) {
  auto o = fake_options();
  o.backpressure = Backpressure::block;
  auto mon = make_monitor(std::move(o));
  ASSERT_TRUE(mon);
  PointCloud mine;
  mine.push_back(1, 2, 3, 4);
  EXPECT_FALSE(mon->take_spare(mine));
  EXPECT_EQ(mine.size(), 1u);
  MonitorReport r;
  EXPECT_FALSE(mon->poll_into(r));
  EXPECT_FALSE(mon->wait_for_into(r, 1ms));
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(mon->submit(scripted_frame(0.5), i).ok());
  mon->close();
  for (uint64_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(i % 2 ? mon->poll_into(r) : mon->wait_for_into(r, 10s));
    EXPECT_EQ(r.sequence, i);
    EXPECT_EQ(r.state, S::nominal);
  }
  EXPECT_FALSE(mon->poll_into(r));
  EXPECT_EQ(r.sequence, 3u);  // untouched
}

}  // namespace
}  // namespace lidarq
