// FallbackScorer on fakes: which frames are rescored where, what each frame says about it, and
// the one warning. (The Monitor's tests drive it through the pipeline; test_no_vulkan.cpp
// without any Vulkan driver; test_device_faults.cpp with injected faults on the real device.)

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "lidarq/fallback_scorer.hpp"
#include "lidarq/sync_scorer.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

RangeImage image(unsigned seed) { return test::random_image(8, 64, seed); }
MetricConfig config() { return test::cells_of(8, 32); }

// A fake device: two frames in flight (scored by cpu at start), the call numbered `fail_at`
// (starts and collects counted together, from 0) fails with `code`.
class FakeDevice : public Scorer {
 public:
  FakeDevice(int fail_at, Errc code) : fail_at_(fail_at), code_(code) {}
  Result<FrameScore> score(const RangeImage& im, const MetricConfig& c) override {
    if (calls_++ == fail_at_) return fail(code_, "fake device failed");
    return cpu_->score(im, c);
  }
  Result<Ticket> start(const RangeImage& im, const MetricConfig& c) override {
    if (calls_++ == fail_at_) return fail(code_, "fake device failed at start");
    return tickets_.push(cpu_->score(im, c));
  }
  Result<FrameScore> collect(Ticket t) override {
    auto r = tickets_.pop(t);
    if (calls_++ == fail_at_) return fail(code_, "fake device failed at collect");
    return r;
  }
  int max_in_flight() const override { return 2; }
  Backend backend() const override { return Backend::vulkan; }
  std::string device() const override { return "fake GPU"; }

 private:
  std::unique_ptr<Scorer> cpu_ = make_scorer(Backend::cpu).value();
  HostTickets tickets_{2};
  int fail_at_;
  Errc code_;
  int calls_ = 0;
};

std::unique_ptr<FallbackScorer> fallback_over(int fail_at, Errc code = Errc::device_lost) {
  FallbackOptions o;
  o.factory = [=](Backend b) -> Result<std::unique_ptr<Scorer>> {
    if (b == Backend::vulkan) return std::unique_ptr<Scorer>(std::make_unique<FakeDevice>(fail_at, code));
    return make_scorer(b);
  };
  auto s = FallbackScorer::create(Backend::vulkan, std::move(o));
  EXPECT_TRUE(s.ok()) << s.error().message;
  return s.ok() ? std::move(s).value() : nullptr;
}

double cpu_score(const RangeImage& im) {
  return *make_scorer(Backend::cpu).value()->score(im, config()).value().score;
}

TEST(FallbackScorer, ALossAtCollectWithTwoFramesInFlightRescoresBothInOrder) {
  auto s = fallback_over(/*fail_at=*/2);  // start 0, start 1, collect 0 fails
  ASSERT_TRUE(s);
  EXPECT_EQ(s->max_in_flight(), 2);
  const RangeImage a = image(1), b = image(2);
  auto ta = s->start(a, config());
  auto tb = s->start(RangeImage(b), config());  // moved in: kept without a copy
  ASSERT_TRUE(ta.ok() && tb.ok());
  EXPECT_FALSE(s->start(a, config()).ok()) << "a third frame in flight";
  const ScoredFrame fa = s->collect_frame(*ta);
  const ScoredFrame fb = s->collect_frame(*tb);
  ASSERT_TRUE(fa.score.ok() && fb.score.ok());
  EXPECT_EQ(fa.backend, Backend::cpu);
  EXPECT_EQ(fb.backend, Backend::cpu);
  EXPECT_EQ(fa.device, "cpu");
  EXPECT_NEAR(*fa.score->score, cpu_score(a), 1e-12);
  EXPECT_NEAR(*fb.score->score, cpu_score(b), 1e-12);
  EXPECT_TRUE(contains(fa.warning, "device_lost")) << fa.warning;
  EXPECT_TRUE(contains(fa.warning, "switched to cpu")) << fa.warning;
  EXPECT_TRUE(contains(fb.warning, "rescored on cpu")) << fb.warning;
  EXPECT_TRUE(s->on_fallback());
  EXPECT_EQ(s->backend(), Backend::cpu);
  EXPECT_EQ(s->max_in_flight(), 1);
  auto w = s->take_warning();
  ASSERT_TRUE(w.has_value());
  EXPECT_EQ(*w, fa.warning);
  EXPECT_FALSE(s->take_warning().has_value());
  // Later frames: cpu, nothing to say.
  auto tc = s->start(a, config());
  ASSERT_TRUE(tc.ok());
  const ScoredFrame fc = s->collect_frame(*tc);
  EXPECT_EQ(fc.backend, Backend::cpu);
  EXPECT_TRUE(fc.warning.empty()) << fc.warning;
}

TEST(FallbackScorer, FramesBeforeTheFailureKeepTheirDevice) {
  auto s = fallback_over(/*fail_at=*/4);  // frames 0 and 1 fine, frame 2's start fails
  ASSERT_TRUE(s);
  std::vector<ScoredFrame> got;
  for (unsigned i = 0; i < 4; ++i) {
    auto t = s->start(image(i), config());
    ASSERT_TRUE(t.ok());
    got.push_back(s->collect_frame(*t));
  }
  for (unsigned i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    ASSERT_TRUE(got[i].score.ok());
    EXPECT_EQ(got[i].backend, i < 2 ? Backend::vulkan : Backend::cpu);
    EXPECT_EQ(got[i].device, i < 2 ? "fake GPU" : "cpu");
    EXPECT_NEAR(*got[i].score->score, cpu_score(image(i)), 1e-12);
    EXPECT_EQ(got[i].warning.empty(), i != 2) << got[i].warning;
  }
}

TEST(FallbackScorer, AFrameErrorIsNotADeviceErrorAndDoesNotFallBack) {
  auto s = fallback_over(/*fail_at=*/0, Errc::invalid_argument);
  ASSERT_TRUE(s);
  const ScoredFrame f = s->score_frame(image(1), config());
  ASSERT_FALSE(f.score.ok());
  EXPECT_EQ(f.score.error().code, Errc::invalid_argument);
  EXPECT_EQ(f.backend, Backend::vulkan);
  EXPECT_TRUE(f.warning.empty());
  EXPECT_FALSE(s->on_fallback());
  EXPECT_FALSE(s->take_warning().has_value());
  EXPECT_TRUE(s->score(image(1), config()).ok());  // the device goes on
}

TEST(FallbackScorer, WithoutAFallbackTheDeviceErrorIsTheFrames) {
  FallbackOptions o;
  o.fallback.reset();
  o.factory = [](Backend) -> Result<std::unique_ptr<Scorer>> {
    return std::unique_ptr<Scorer>(std::make_unique<FakeDevice>(0, Errc::device_lost));
  };
  auto s = FallbackScorer::create(Backend::vulkan, std::move(o));
  ASSERT_TRUE(s.ok());
  const ScoredFrame f = (*s)->score_frame(image(1), config());
  ASSERT_FALSE(f.score.ok());
  EXPECT_EQ(f.score.error().code, Errc::device_lost);
  EXPECT_FALSE((*s)->on_fallback());
}

TEST(FallbackScorer, ABatchIsRescoredWholeOnTheFallback) {
  auto s = fallback_over(/*fail_at=*/1);  // the second frame of the batch fails
  ASSERT_TRUE(s);
  const std::vector<RangeImage> frames = {image(1), image(2), image(3)};
  auto got = s->score_batch(frames, config());
  ASSERT_TRUE(got.ok()) << got.error().message;
  ASSERT_EQ(got->size(), 3u);
  // The cpu batch shares its GEMMs across frames: float rounding differs from one by one.
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(*(*got)[i].score, cpu_score(frames[i]), 1e-6);
  EXPECT_EQ(s->backend(), Backend::cpu);
  EXPECT_TRUE(s->take_warning().has_value());
}

}  // namespace
}  // namespace lidarq
