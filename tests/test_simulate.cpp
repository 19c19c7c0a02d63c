// The synthetic scene, the noise models and the baselines, and the evidence checks: on a
// synthetic 32 x 1024 frame at 4 x 64 cells the metric scores every noise model below the
// clean frame, and falls with severity.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "lidarq/baselines.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/simulate.hpp"

namespace lidarq {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;

ImageGeometry small_geometry() {
  ImageGeometry g;
  g.rows = 32;
  g.cols = 1024;
  g.el_max_deg = 3.0;
  g.el_min_deg = -25.0;
  return g;
}

MetricConfig small_cells() {
  MetricConfig c;
  c.cell_rows = 4;
  c.cell_cols = 64;
  return c;
}

NoiseContext context_for(const ImageGeometry& g, uint64_t seed = 3) {
  NoiseContext ctx;
  ctx.geometry = g;
  ctx.seed = seed;
  return ctx;
}

PointCloud clean_frame(const ImageGeometry& g, uint64_t seed = 7, SensorModel sensor = {}) {
  auto cloud = simulate_frame(g, SceneParams{}, sensor, seed);
  EXPECT_TRUE(cloud.ok()) << cloud.error().message;
  return std::move(cloud).value();
}

PointCloud noisy(const PointCloud& cloud, NoiseKind kind, double severity, const ImageGeometry& g,
                 NoiseStats* stats = nullptr, uint64_t seed = 3) {
  auto out = apply_noise(cloud, NoiseSpec{kind, severity}, context_for(g, seed), stats);
  EXPECT_TRUE(out.ok()) << out.error().message;
  return std::move(out).value();
}

bool same_points(const PointCloud& a, const PointCloud& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z && a.intensity == b.intensity && a.ring == b.ring &&
         a.label == b.label;
}

double range_of(const PointCloud& c, std::size_t i) {
  return std::sqrt(double(c.x[i]) * c.x[i] + double(c.y[i]) * c.y[i] + double(c.z[i]) * c.z[i]);
}

std::map<uint32_t, std::size_t> label_counts(const PointCloud& c) {
  std::map<uint32_t, std::size_t> counts;
  for (uint32_t l : c.label) ++counts[l];
  return counts;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// ---- the scene ---------------------------------------------------------------------------

TEST(Scene, SameSeedSameCloudOtherSeedOtherCloud) {
  const ImageGeometry g = small_geometry();
  EXPECT_TRUE(same_points(clean_frame(g, 7), clean_frame(g, 7)));
  EXPECT_FALSE(same_points(clean_frame(g, 7), clean_frame(g, 8)));
}

TEST(Scene, EmptySceneBeamsBelowTheHorizonHitTheGroundAtHeightOverSine) {
  const ImageGeometry g = small_geometry();
  SensorModel sensor;
  sensor.range_noise_m = 0.0;
  sensor.intensity_noise = 0.0;
  const PointCloud cloud = render_scene(Scene{}, g, sensor, 1).value();
  std::size_t expected = 0;
  for (int u = 0; u < g.rows; ++u) {
    const double el = g.row_angle(u);
    if (el < 0 && sensor.height_m / std::sin(-el * kRad) <= sensor.max_range_m) expected += g.cols;
  }
  ASSERT_EQ(cloud.size(), expected);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double el = g.row_angle(cloud.ring[i]);
    ASSERT_NEAR(range_of(cloud, i), sensor.height_m / std::sin(-el * kRad), 1e-3) << "point " << i;
    ASSERT_NEAR(cloud.z[i], -sensor.height_m, 1e-3);
    ASSERT_EQ(cloud.label[i], kLabelOriginal);
  }
}

TEST(Scene, ABoxInFrontOccludesTheGround) {
  const ImageGeometry g = small_geometry();
  SensorModel sensor;
  sensor.range_noise_m = 0.0;
  Scene scene;
  scene.boxes.push_back(SceneBox{10.0, 14.0, -1.0, 1.0, 0.0, 1.5, 0.6});  // a car 10 m ahead
  const PointCloud cloud = render_scene(scene, g, sensor, 1).value();
  int on_box = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double az = std::atan2(cloud.y[i], cloud.x[i]) / kRad;
    const double el = g.row_angle(cloud.ring[i]);
    const double ground = el < 0 ? sensor.height_m / std::sin(-el * kRad) : INFINITY;
    // Straight ahead, every beam whose ground hit lies beyond the box's rear face (or that
    // would have missed the ground) stops at the box's front face.
    if (std::abs(az) < 2.0 && ground * std::cos(el * kRad) > 14.0 &&
        10.0 * std::tan(el * kRad) + sensor.height_m < 1.5) {
      EXPECT_NEAR(cloud.x[i], 10.0, 1e-3) << "row " << cloud.ring[i] << " az " << az;
      ++on_box;
    }
  }
  EXPECT_GT(on_box, 20);
}

TEST(Scene, RoadSceneFillsItsBeamsWithRingsLabelsAndRangesInBounds) {
  const ImageGeometry g = small_geometry();
  const SensorModel sensor;
  const PointCloud cloud = clean_frame(g);
  ASSERT_EQ(cloud.ring.size(), cloud.size());
  ASSERT_EQ(cloud.label.size(), cloud.size());
  // Buildings on both sides close the view: nearly every beam returns.
  EXPECT_GT(cloud.size(), 0.9 * g.pixels());
  ProjectionStats stats;
  const RangeImage image = project(cloud, g, &stats).value();
  EXPECT_EQ(stats.pixels_filled, cloud.size()) << "one return per beam, each in its own pixel";
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_LE(range_of(cloud, i), sensor.max_range_m + 0.2);
    ASSERT_GE(cloud.intensity[i], 0.0f);
    ASSERT_LE(cloud.intensity[i], sensor.intensity_max);
  }
  EXPECT_EQ(label_counts(cloud).size(), 1u);
}

TEST(Scene, IntensityFollowsTheSensorScale) {
  const ImageGeometry g = small_geometry();
  SensorModel eight_bit;
  eight_bit.intensity_max = 255.0;
  const PointCloud unit = clean_frame(g), scaled = clean_frame(g, 7, eight_bit);
  ASSERT_EQ(unit.size(), scaled.size());
  for (std::size_t i = 0; i < unit.size(); ++i)
    ASSERT_NEAR(scaled.intensity[i], 255.0 * unit.intensity[i], 1e-3);
}

TEST(Scene, ElevationTableBeamsLandInTheirOwnRows) {
  ImageGeometry g = small_geometry();
  g.cols = 256;
  // Dense near the horizon, sparse below, as real 32- and 64-beam units are.
  for (int u = 0; u < g.rows; ++u) g.row_elevation_deg.push_back(2.0 - 0.3 * u - 0.02 * u * u);
  g.el_min_deg = g.row_elevation_deg.back() - 0.1;
  const PointCloud cloud = clean_frame(g);
  const RangeImage image = project(cloud, g).value();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double el = std::atan2(cloud.z[i], std::hypot(cloud.x[i], cloud.y[i])) / kRad;
    ASSERT_NEAR(el, g.row_elevation_deg[cloud.ring[i]], 1e-4);
  }
  EXPECT_FALSE(render_scene(Scene{}, ImageGeometry{.rows = 0, .row_elevation_deg = {}}, SensorModel{}, 1).ok());
}

// ---- noise -------------------------------------------------------------------------------

TEST(NoiseSpec, ParsesKindAndSeverity) {
  auto spec = parse_noise_spec("rain:0.3");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  EXPECT_EQ(spec->kind, NoiseKind::rain905);
  EXPECT_DOUBLE_EQ(spec->severity, 0.3);
  for (NoiseKind k : noise_kinds()) {
    EXPECT_EQ(parse_noise_kind(to_string(k)), k);
    auto s = parse_noise_spec(std::string(to_string(k)) + ":1");
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->kind, k);
  }
  for (const char* bad : {"fog", "smog:0.2", "fog:1.5", "fog:-0.1", "fog:abc", "fog:", "fog:0.5x",
                          "fog:nan"})
    EXPECT_FALSE(parse_noise_spec(bad).ok()) << bad;
}

TEST(Noise, SeverityZeroLeavesTheCloudUnchanged) {
  const ImageGeometry g = small_geometry();
  const PointCloud clean = clean_frame(g);
  for (NoiseKind k : noise_kinds()) {
    NoiseStats stats;
    const PointCloud out = noisy(clean, k, 0.0, g, &stats);
    EXPECT_TRUE(same_points(out, clean)) << to_string(k);
    EXPECT_EQ(stats.added + stats.dropped + stats.changed, 0u) << to_string(k);
  }
}

TEST(Noise, SameSeedSameNoiseOtherSeedOtherNoise) {
  const ImageGeometry g = small_geometry();
  const PointCloud clean = clean_frame(g);
  for (NoiseKind k : noise_kinds()) {
    EXPECT_TRUE(same_points(noisy(clean, k, 0.5, g, nullptr, 3), noisy(clean, k, 0.5, g, nullptr, 3)))
        << to_string(k);
    EXPECT_FALSE(same_points(noisy(clean, k, 0.5, g, nullptr, 3), noisy(clean, k, 0.5, g, nullptr, 4)))
        << to_string(k);
  }
}

TEST(Noise, RejectsBadInput) {
  const ImageGeometry g = small_geometry();
  PointCloud cloud = clean_frame(g);
  EXPECT_FALSE(apply_noise(cloud, {NoiseKind::fog, 1.5}, context_for(g)).ok());
  NoiseContext no_scale = context_for(g);
  no_scale.intensity_max = 0.0;
  EXPECT_FALSE(apply_noise(cloud, {NoiseKind::fog, 0.5}, no_scale).ok());
  cloud.intensity.pop_back();
  EXPECT_FALSE(apply_noise(cloud, {NoiseKind::fog, 0.5}, context_for(g)).ok());
}

// What each model must add, change or drop, by label, and that it grows with severity.
struct Expectation {
  NoiseKind kind;
  std::vector<uint32_t> added_labels;
  bool drops;
  bool changes;
};

TEST(Noise, EachModelLabelsWhatItDidAndScalesWithSeverity) {
  const ImageGeometry g = small_geometry();
  const PointCloud clean = clean_frame(g);
  const std::vector<Expectation> expectations = {
      {NoiseKind::rain905, {kLabelRainDrop, kLabelSpray}, true, true},
      {NoiseKind::rain1550, {kLabelRainCluster}, true, true},
      {NoiseKind::fog, {kLabelFog}, true, true},
      {NoiseKind::snow, {kLabelSnow}, true, true},
      {NoiseKind::dust, {kLabelDust}, true, false},
      {NoiseKind::emi, {kLabelEmi}, false, false},
      {NoiseKind::fault, {kLabelFault}, false, true},
  };
  for (const Expectation& e : expectations) {
    SCOPED_TRACE(to_string(e.kind));
    NoiseStats low, high;
    const PointCloud a = noisy(clean, e.kind, 0.25, g, &low);
    const PointCloud b = noisy(clean, e.kind, 1.0, g, &high);
    for (const auto* out : {&a, &b}) {
      const NoiseStats& s = out == &a ? low : high;
      ASSERT_EQ(out->size(), s.kept + s.added);
      ASSERT_EQ(s.kept + s.dropped, clean.size());
      auto counts = label_counts(*out);
      std::size_t added = 0;
      for (uint32_t l : e.added_labels) {
        EXPECT_GT(counts[l], 0u) << "label " << l;
        added += counts[l];
      }
      EXPECT_EQ(added, s.added) << "no other label is added";
      EXPECT_EQ(counts[kLabelChanged], s.changed);
      EXPECT_EQ(counts[kLabelOriginal], s.kept - s.changed);
      // Mild attenuation (snow) may drop nothing at low severity; at severity 1 it must.
      if (out == &b || !e.drops) {
        EXPECT_EQ(s.dropped > 0, e.drops);
      }
      EXPECT_EQ(s.changed > 0, e.changes);
      // Originals first, then the added points.
      for (std::size_t i = 0; i < s.kept; ++i)
        ASSERT_TRUE(out->label[i] == kLabelOriginal || out->label[i] == kLabelChanged);
      for (std::size_t i = s.kept; i < out->size(); ++i)
        ASSERT_FALSE(out->label[i] == kLabelOriginal || out->label[i] == kLabelChanged);
      ASSERT_EQ(out->ring.size(), out->size());
    }
    EXPECT_GT(high.added, low.added);
    if (e.drops) {
      EXPECT_GT(high.dropped, low.dropped);
    }
  }
}

TEST(Noise, AttenuationOnlyDimsAndDropsMoreFarAway) {
  const ImageGeometry g = small_geometry();
  const PointCloud clean = clean_frame(g);
  NoiseStats stats;
  const PointCloud out = noisy(clean, NoiseKind::rain1550, 1.0, g, &stats);
  // Survivors keep their order, so walk both clouds together.
  std::size_t j = 0, near_lost = 0, near = 0, far_lost = 0, far = 0;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    const double r = range_of(clean, i);
    const bool kept = j < stats.kept && out.x[j] == clean.x[i] && out.y[j] == clean.y[i];
    (r < 20 ? near : far) += 1;
    if (!kept) {
      (r < 20 ? near_lost : far_lost) += 1;
      continue;
    }
    ASSERT_LE(out.intensity[j], clean.intensity[i]);
    ++j;
  }
  ASSERT_EQ(j, stats.kept);
  EXPECT_LT(double(near_lost) / near, double(far_lost) / far);
}

TEST(Noise, SnowFlakesSitNearTheSensorWithNoIntensity) {
  const ImageGeometry g = small_geometry();
  const PointCloud out = noisy(clean_frame(g), NoiseKind::snow, 1.0, g);
  std::vector<double> ranges;
  std::size_t dark = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out.label[i] != kLabelSnow) continue;
    ranges.push_back(range_of(out, i));
    dark += out.intensity[i] == 0.0f;
  }
  ASSERT_GT(ranges.size(), 1000u);
  EXPECT_NEAR(median(ranges), 6.5, 0.3);  // WADS: falling snow's median range is about 6.5 m
  EXPECT_GT(double(dark) / ranges.size(), 0.85);
}

TEST(Noise, FaultNoiseIsBrightAndEmiIsDim) {
  const ImageGeometry g = small_geometry();
  NoiseContext ctx = context_for(g);
  ctx.intensity_max = 255.0;
  SensorModel eight_bit;
  eight_bit.intensity_max = 255.0;
  const PointCloud clean = clean_frame(g, 7, eight_bit);
  const PointCloud fault = apply_noise(clean, {NoiseKind::fault, 0.5}, ctx).value();
  const PointCloud emi = apply_noise(clean, {NoiseKind::emi, 0.5}, ctx).value();
  for (std::size_t i = 0; i < fault.size(); ++i)
    if (fault.label[i] == kLabelFault) {
      ASSERT_GE(fault.intensity[i], 0.85f * 255.0f);
    }
  for (std::size_t i = 0; i < emi.size(); ++i)
    if (emi.label[i] == kLabelEmi) {
      ASSERT_LE(emi.intensity[i], 0.03f * 255.0f);
    }
}

TEST(Noise, DustFillsOneSectorAtFiveToFifteenMetres) {
  const ImageGeometry g = small_geometry();
  const PointCloud out = noisy(clean_frame(g), NoiseKind::dust, 1.0, g);
  std::vector<double> az;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out.label[i] != kLabelDust) continue;
    ASSERT_GE(range_of(out, i), 5.0);
    ASSERT_LE(range_of(out, i), 15.0);
    az.push_back(std::atan2(out.y[i], out.x[i]) / kRad);
  }
  ASSERT_GT(az.size(), 100u);
  // Every dust point is within 40 degrees of the first one, around the circle.
  for (double a : az) {
    const double d = std::abs(std::remainder(a - az.front(), 360.0));
    ASSERT_LE(d, 40.5);
  }
}

TEST(Noise, LabelledInputKeepsItsLabelsAndRingsAndChains) {
  const ImageGeometry g = small_geometry();
  PointCloud cloud = clean_frame(g);
  std::fill(cloud.label.begin(), cloud.label.end(), 42u);
  NoiseStats stats;
  const PointCloud rain = noisy(cloud, NoiseKind::rain905, 0.5, g, &stats);
  for (std::size_t i = 0; i < stats.kept; ++i) ASSERT_EQ(rain.label[i], 42u);
  // A second model keeps the first one's labels on everything it does not drop.
  NoiseStats second;
  const PointCloud both = noisy(rain, NoiseKind::emi, 0.5, g, &second);
  EXPECT_EQ(std::vector<uint32_t>(both.label.begin(), both.label.begin() + rain.size()), rain.label);
  // Without rings in, no rings out.
  cloud.ring.clear();
  EXPECT_FALSE(noisy(cloud, NoiseKind::emi, 0.5, g).has_ring());
}

// Presets plug in through their geometry and intensity scale: uneven beam tables, a
// forward-looking unit's narrow field of view, 8-bit intensity. Every model's output stays on
// the sensor's beams and inside its field of view.
TEST(Noise, EveryModelWorksOnEverySensorPresetsGeometry) {
  for (const char* name : {"vlp16", "hdl64", "wads", "forward-120x25"}) {
    SCOPED_TRACE(name);
    auto preset = sensor_preset(name, 512);
    ASSERT_TRUE(preset.ok()) << preset.error().message;
    SensorModel sensor;
    sensor.intensity_max = preset->intensity_max;
    const PointCloud clean = clean_frame(preset->geometry, 7, sensor);
    ASSERT_GT(clean.size(), 0u);
    NoiseContext ctx = context_for(preset->geometry);
    ctx.intensity_max = preset->intensity_max;
    for (NoiseKind k : noise_kinds()) {
      NoiseStats stats;
      auto out = apply_noise(clean, {k, 0.5}, ctx, &stats);
      ASSERT_TRUE(out.ok()) << to_string(k) << ": " << out.error().message;
      EXPECT_GT(stats.added, 0u) << to_string(k);
      ProjectionStats projected;
      ASSERT_TRUE(project(*out, preset->geometry, &projected).ok());
      EXPECT_EQ(projected.out_of_fov + projected.invalid, 0u) << to_string(k);
      for (float gamma : out->intensity) ASSERT_LE(gamma, preset->intensity_max);
    }
  }
}

// ---- baselines ---------------------------------------------------------------------------

PointCloud grid_cluster(float cx, float cy, float cz, int side, float spacing) {
  PointCloud c;
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j) c.push_back(cx + i * spacing, cy + j * spacing, cz, 1.0f);
  return c;
}

TEST(Baselines, RorAndDrorRemoveAnIsolatedPointAndKeepADenseCluster) {
  // A 5 x 5 patch 2 cm apart straddling voxel boundaries at 0, and one point 3 m away.
  PointCloud c = grid_cluster(-0.04f, -0.04f, 0.0f, 5, 0.02f);
  c.push_back(3.0f, 0.0f, 0.0f, 1.0f);
  const auto ror = radius_outlier_removal(c, RorParams{0.1, 3}).value();
  const auto dror = dynamic_radius_outlier_removal(c, DrorParams{}).value();
  for (const OutlierResult* r : {&ror, &dror}) {
    EXPECT_EQ(r->removed_count, 1u);
    EXPECT_EQ(r->removed.back(), 1);
    EXPECT_DOUBLE_EQ(r->fraction, 1.0 / 26.0);
  }
  EXPECT_EQ(radius_outlier_removal(PointCloud{}, RorParams{}).value().fraction, 0.0);
  EXPECT_FALSE(radius_outlier_removal(c, RorParams{0.0, 3}).ok());
}

TEST(Baselines, DrorRadiusGrowsWithRange) {
  // Two points 0.5 m apart: an outlier pair at 5 m, a neighbourhood at 100 m where beams are
  // that far apart (3 * 100 m * 0.176 deg = 0.92 m).
  PointCloud c;
  for (float x : {5.0f, 100.0f}) {
    c.push_back(x, 0.0f, 0.0f, 1.0f);
    c.push_back(x, 0.5f, 0.0f, 1.0f);
  }
  DrorParams p;
  p.min_neighbors = 1;
  const auto r = dynamic_radius_outlier_removal(c, p).value();
  EXPECT_EQ(r.removed, (std::vector<uint8_t>{1, 1, 0, 0}));
}

// The fast filter against the plain O(n^2) definition on a random cloud of awkward size.
TEST(Baselines, DrorMatchesBruteForceOnRandomPoints) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> pos(-30.0f, 30.0f);
  PointCloud c;
  for (int i = 0; i < 997; ++i) c.push_back(pos(rng), pos(rng), pos(rng) * 0.1f, 1.0f);
  for (int i = 0; i < 200; ++i) c.push_back(c.x[i] + 0.05f, c.y[i], c.z[i], 1.0f);  // some pairs
  DrorParams p;
  p.min_neighbors = 2;
  p.beta = 30.0;  // radii from 0.04 to ~4 m: exercises every level
  const auto fast = dynamic_radius_outlier_removal(c, p).value();
  const double alpha = p.angular_resolution_deg * kRad;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double radius = std::max(p.radius_min_m, p.beta * range_of(c, i) * alpha);
    int n = 0;
    for (std::size_t j = 0; j < c.size(); ++j) {
      const double dx = c.x[j] - c.x[i], dy = c.y[j] - c.y[i], dz = c.z[j] - c.z[i];
      if (j != i && dx * dx + dy * dy + dz * dz <= radius * radius) ++n;
    }
    ASSERT_EQ(fast.removed[i], n < p.min_neighbors ? 1 : 0) << "point " << i << " radius " << radius;
  }
}

TEST(Baselines, ImageBaselinesOnAHandMadeImage) {
  // 2 x 4 image, 2 x 2 cells: left cell ranges {1, 3, 5, 7} (variance 5), right cell {4} and
  // three empty pixels (variance 0).
  ImageGeometry g;
  g.rows = 2;
  g.cols = 4;
  RangeImage im = RangeImage::empty(g);
  im.range = {1, 3, 4, 0, 5, 7, 0, 0};
  im.intensity = {1, 1, 2, 0, 1, 1, 0, 0};
  MetricConfig c;
  c.cell_rows = 2;
  c.cell_cols = 2;
  const BaselineScores s = image_baselines(im, c).value();
  EXPECT_DOUBLE_EQ(s.range_variance, (5.0 + 0.0) / 2);
  EXPECT_DOUBLE_EQ(s.valid_pixels, 5.0);
  EXPECT_DOUBLE_EQ(s.empty_cell_fraction, 0.0);
  EXPECT_DOUBLE_EQ(s.mean_intensity, 6.0 / 5);
  im.range = {1, 3, 0, 0, 5, 7, 0, 0};
  EXPECT_DOUBLE_EQ(image_baselines(im, c).value().empty_cell_fraction, 0.5);
  EXPECT_DOUBLE_EQ(s.anomaly_score(Baseline::valid_pixels), -5.0);
  EXPECT_DOUBLE_EQ(s.anomaly_score(Baseline::range_variance), 2.5);
  c.cell_cols = 3;  // does not divide the image
  EXPECT_FALSE(image_baselines(im, c).ok());
}

// ---- the evidence ------------------------------------------------------------------------

class Evidence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    geometry_ = new ImageGeometry(small_geometry());
    clean_ = new PointCloud(clean_frame(*geometry_));
    std::vector<double> gamma(clean_->intensity.begin(), clean_->intensity.end());
    gamma_ref_ = median(gamma);
  }
  static void TearDownTestSuite() {
    delete geometry_;
    delete clean_;
  }

  static double score(const PointCloud& cloud, std::optional<double> gamma_ref = std::nullopt) {
    MetricConfig c = small_cells();
    c.gamma_ref = gamma_ref;
    c.intensity = IntensityMode::paper;  // these checks pin down the paper's K * I
    const RangeImage image = project(cloud, *geometry_).value();
    auto s = make_reference_scorer()->score(image, c);
    EXPECT_TRUE(s.ok()) << s.error().message;
    return s->score.value_or(NAN);
  }

  static ImageGeometry* geometry_;
  static PointCloud* clean_;
  static double gamma_ref_;
};
ImageGeometry* Evidence::geometry_ = nullptr;
PointCloud* Evidence::clean_ = nullptr;
double Evidence::gamma_ref_ = 0.0;

TEST_F(Evidence, EveryScatteringModelScoresBelowTheCleanFrame) {
  const double clean = score(*clean_), clean_k = score(*clean_, gamma_ref_);
  RecordProperty("clean", std::to_string(clean));
  for (NoiseKind k : noise_kinds()) {
    if (k == NoiseKind::rain1550) continue;  // clustered: the next test
    const PointCloud n = noisy(*clean_, k, 0.5, *geometry_);
    const double s = score(n), s_k = score(n, gamma_ref_);
    RecordProperty(to_string(k), std::to_string(s));
    EXPECT_LT(s, clean - 0.02) << to_string(k) << " at 0.5, multiplier off";
    EXPECT_LT(s_k, clean_k - 0.02) << to_string(k) << " at 0.5, gamma_ref " << gamma_ref_;
  }
}

// The paper's hard case. The clusters are dense at one range, and the frame's real surfaces
// stay autocorrelated while they dim, so Moran's I hardly moves. With the multiplier on, the
// paper's K * I makes it worse: K > 1 on the dimmed cells raises every positive I, so the frame
// scores *higher* than clean. Only the intensity itself sees it. This test pins that finding
// down; if the metric's combination of K and I changes, revisit it (docs/SIMULATION.md).
TEST_F(Evidence, ClusteredRain1550EvadesTheSpatialTermAndThePapersMultiplier) {
  const PointCloud n = noisy(*clean_, NoiseKind::rain1550, 0.5, *geometry_);
  const double clean = score(*clean_), noisy_i = score(n);
  const double clean_k = score(*clean_, gamma_ref_), noisy_k = score(n, gamma_ref_);
  RecordProperty("clean_I", std::to_string(clean));
  RecordProperty("rain1550_I", std::to_string(noisy_i));
  RecordProperty("clean_KI", std::to_string(clean_k));
  RecordProperty("rain1550_KI", std::to_string(noisy_k));
  EXPECT_NEAR(noisy_i, clean, 0.03);
  EXPECT_GT(noisy_k, clean_k);
  const MetricConfig c = small_cells();
  const double dim_clean = image_baselines(project(*clean_, *geometry_).value(), c)->mean_intensity;
  const double dim_noisy = image_baselines(project(n, *geometry_).value(), c)->mean_intensity;
  EXPECT_LT(dim_noisy, 0.75 * dim_clean);
}

// Monotone within a tolerance of 0.01 per step: the draws at each severity are independent
// samples, so a step may wobble by the noise of one frame.
TEST_F(Evidence, ScoreFallsWithSeverityForEmiAndRain905) {
  for (NoiseKind k : {NoiseKind::emi, NoiseKind::rain905}) {
    double previous = score(*clean_);
    for (double s : {0.25, 0.5, 0.75, 1.0}) {
      const double now = score(noisy(*clean_, k, s, *geometry_));
      RecordProperty(std::string(to_string(k)) + "_" + std::to_string(s), std::to_string(now));
      EXPECT_LE(now, previous + 0.01) << to_string(k) << " at severity " << s;
      previous = now;
    }
  }
}

}  // namespace
}  // namespace lidarq
