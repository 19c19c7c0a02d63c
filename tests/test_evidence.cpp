// The evidence docs/EVALUATION.md rests on, as checks that fail when a change breaks it: under
// the shipped defaults the real WADS snow frame scores below the same frame without its snow,
// the score falls monotonically with the severity of several noise models, and the default
// intensity mode catches the 1550 nm rain that the paper's K*I rewards. cpu backend (fast,
// within 1e-4 of the reference).

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "lidarq/labels.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/simulate.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

double median_of(std::vector<float> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The shipped defaults for a sensor: the setup `lidarq score --sensor NAME [--gamma-ref G]`
// makes, with rows from rings where the sensor has a convention (the synthetic frames carry
// rings; the study scores them so).
FrameSetup defaults_for(const std::string& sensor, std::optional<double> gamma_ref,
                        std::optional<IntensityMode> intensity = {}) {
  SetupRequest request;
  request.flags.sensor = sensor;
  request.flags.gamma_ref = gamma_ref;
  request.flags.intensity = intensity;
  auto p = sensor_preset(sensor);
  EXPECT_TRUE(p);
  if (p && !p->rings.ring_to_row.empty()) request.flags.rows_from = RowsFrom::ring;
  auto setup = make_frame_setup(request);
  EXPECT_TRUE(setup) << setup.error().message;
  return setup ? *setup : FrameSetup{};
}

double score(Scorer& scorer, const PointCloud& cloud, const FrameSetup& setup) {
  auto frame = frame_image(cloud, setup);
  EXPECT_TRUE(frame) << frame.error().message;
  if (!frame) return 0.0;
  auto s = scorer.score(frame->image, setup.metric);
  EXPECT_TRUE(s && s->score) << (s ? "no score" : s.error().message);
  return s && s->score ? *s->score : 0.0;
}

TEST(Evidence, DefaultsOrderTheWadsFrameBelowItselfWithoutSnow) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("wads_snow_sample/sample.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud) << cloud.error().message;
  ASSERT_TRUE(attach_labels(*cloud, test::data_path("wads_snow_sample/sample.label")));
  PointCloud clear;
  std::vector<float> clear_intensity;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const uint32_t l = cloud->label[i];
    if (l == 110 || l == 111) continue;
    clear.push_back(cloud->x[i], cloud->y[i], cloud->z[i], cloud->intensity[i]);
    clear_intensity.push_back(cloud->intensity[i]);
  }
  ASSERT_GT(cloud->size() - clear.size(), 20000u);  // the frame's 28k snow points
  const double gamma_ref = median_of(clear_intensity);
  EXPECT_NEAR(gamma_ref, 10.0, 2.0);  // the nominal intensity the data README gives

  auto scorer = make_scorer(Backend::cpu);
  ASSERT_TRUE(scorer);
  for (std::optional<double> g : {std::optional<double>{}, std::optional<double>{gamma_ref}}) {
    const FrameSetup setup = defaults_for("wads", g);
    const double with_snow = score(**scorer, *cloud, setup);
    const double without = score(**scorer, clear, setup);
    EXPECT_LT(with_snow, without - 0.1)
        << "gamma_ref " << (g ? std::to_string(*g) : "off") << ", intensity "
        << to_string(setup.metric.intensity) << ", k " << setup.metric.k;
  }
}

class Sweep : public ::testing::Test {
 protected:
  void SetUp() override {
    auto p = sensor_preset("hdl32");
    ASSERT_TRUE(p);
    preset_ = *p;
    SensorModel sensor;
    sensor.intensity_max = preset_.intensity_max;
    auto c = simulate_frame(preset_.geometry, SceneParams{}, sensor, 1);
    ASSERT_TRUE(c);
    clean_ = std::move(c).value();
    gamma_ref_ = median_of(clean_.intensity);
    auto s = make_scorer(Backend::cpu);
    ASSERT_TRUE(s);
    scorer_ = std::move(s).value();
  }
  PointCloud noisy(NoiseKind kind, double severity) {
    NoiseContext context;
    context.geometry = preset_.geometry;
    context.intensity_max = preset_.intensity_max;
    context.seed = 7;  // the same draw at every severity: the sweep varies only the severity
    auto n = apply_noise(clean_, NoiseSpec{kind, severity}, context);
    EXPECT_TRUE(n);
    return n ? std::move(n).value() : PointCloud{};
  }
  SensorPreset preset_;
  PointCloud clean_;
  double gamma_ref_ = 0;
  std::unique_ptr<Scorer> scorer_;
};

TEST_F(Sweep, ScoreFallsWithSeverityUnderTheDefaults) {
  for (NoiseKind kind : {NoiseKind::rain905, NoiseKind::snow, NoiseKind::emi, NoiseKind::fault}) {
    for (std::optional<double> g : {std::optional<double>{}, std::optional<double>{gamma_ref_}}) {
      const FrameSetup setup = defaults_for("hdl32", g);
      double previous = score(*scorer_, clean_, setup);
      for (double s : {0.25, 0.5, 0.75, 1.0}) {
        const double now = score(*scorer_, noisy(kind, s), setup);
        EXPECT_LT(now, previous) << to_string(kind) << " at " << s << ", gamma_ref "
                                 << (g ? "on" : "off");
        previous = now;
      }
    }
  }
}

TEST_F(Sweep, DefaultIntensityModeCatchesRain1550ThatThePapersKIRewards) {
  const PointCloud rain = noisy(NoiseKind::rain1550, 0.5);
  // The default: a dim clustered cell moves toward anomalous.
  const FrameSetup dflt = defaults_for("hdl32", gamma_ref_);
  EXPECT_LT(score(*scorer_, rain, dflt), score(*scorer_, clean_, dflt) - 0.02);
  // The paper's K*I, kept as an option: the same frame looks cleaner than the clean one.
  const FrameSetup paper = defaults_for("hdl32", gamma_ref_, IntensityMode::paper);
  EXPECT_GT(score(*scorer_, rain, paper), score(*scorer_, clean_, paper));
}

}  // namespace
}  // namespace lidarq
