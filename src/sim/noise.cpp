// The noise models. Each one is a few lines over NoiseBuilder, which keeps the bookkeeping
// (surviving originals first, then added points, labels, rings, counts) in one place.
// docs/SIMULATION.md states each model's form, its constants and its sources.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "core/project_points.hpp"
#include "lidarq/simulate.hpp"
#include "sim/random.hpp"

namespace lidarq {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;
constexpr float kNone = std::numeric_limits<float>::infinity();

// The detection floor, as a fraction of intensity_max, below which an attenuated return is
// lost (attenuate_below_floor).
constexpr double kDetectionFloor = 0.02;

class NoiseBuilder {
 public:
  NoiseBuilder(const PointCloud& in, const NoiseContext& ctx, uint64_t stream)
      : in_(in), ctx_(ctx), g_(ctx.geometry), rng_(ctx.seed, stream) {
    fate_.assign(in.size(), Fate::kept);
    new_intensity_.assign(in.intensity.begin(), in.intensity.end());
    range_scale_.assign(in.size(), 1.0f);
  }

  sim::Random& rng() { return rng_; }
  const ImageGeometry& geometry() const { return g_; }
  double imax() const { return ctx_.intensity_max; }
  double sensor_height() const { return ctx_.sensor_height_m; }
  double max_range() const { return ctx_.max_range_m; }
  std::size_t originals() const { return in_.size(); }
  double range(std::size_t i) const {
    return std::sqrt(double(in_.x[i]) * in_.x[i] + double(in_.y[i]) * in_.y[i] +
                     double(in_.z[i]) * in_.z[i]);
  }
  double intensity(std::size_t i) const { return in_.intensity[i]; }

  void drop(std::size_t i) { fate_[i] = Fate::dropped; }
  bool dropped(std::size_t i) const { return fate_[i] == Fate::dropped; }
  void set_intensity(std::size_t i, double gamma) {
    if (fate_[i] == Fate::dropped) return;
    new_intensity_[i] = static_cast<float>(gamma);
    fate_[i] = Fate::changed;
  }
  void scale_range(std::size_t i, double factor) {
    if (fate_[i] == Fate::dropped) return;
    range_scale_[i] = static_cast<float>(factor);
    fate_[i] = Fate::changed;
  }

  // The pixel of an original point (nearest beam when the geometry has an elevation table),
  // or -1 outside the field of view.
  int pixel_of(std::size_t i) const {
    const double x = in_.x[i], y = in_.y[i], z = in_.z[i];
    const int u = row_of(std::atan2(z, std::hypot(x, y)) / kRad);
    const int v = col_of(std::atan2(y, x) / kRad);
    return u < 0 || v < 0 ? -1 : u * g_.cols + v;
  }

  // The nearest original range in each pixel (infinity where none): what a first-return
  // sensor would have reported on that beam.
  std::vector<float> nearest_per_pixel() const {
    std::vector<float> nearest(static_cast<std::size_t>(g_.pixels()), kNone);
    for (std::size_t i = 0; i < in_.size(); ++i) {
      const int p = pixel_of(i);
      if (p >= 0) nearest[p] = std::min(nearest[p], static_cast<float>(range(i)));
    }
    return nearest;
  }

  // Drops every original whose beam now returns from a medium in front of it.
  void drop_occluded(const std::vector<float>& medium_range) {
    for (std::size_t i = 0; i < in_.size(); ++i) {
      const int p = pixel_of(i);
      if (p >= 0 && medium_range[p] < range(i)) drop(i);
    }
  }

  // Adds a return on beam `row` at azimuth `az_deg`, range r.
  void add_on_beam(int row, double az_deg, double r, double gamma, uint32_t label) {
    const double el = g_.row_angle(row) * kRad, az = az_deg * kRad;
    added_.push_back(static_cast<float>(r * std::cos(el) * std::cos(az)),
                     static_cast<float>(r * std::cos(el) * std::sin(az)),
                     static_cast<float>(r * std::sin(el)),
                     static_cast<float>(std::clamp(gamma, 0.0, imax())));
    added_.ring.push_back(static_cast<uint16_t>(row));
    added_.label.push_back(label);
  }
  // Adds a return on a beam drawn uniformly over the field of view.
  void add_anywhere(double r, double gamma, uint32_t label) {
    const int row = static_cast<int>(rng_.below(static_cast<uint64_t>(g_.rows)));
    add_on_beam(row, rng_.uniform(g_.az_min_deg, g_.az_max_deg), r, gamma, label);
  }
  // Adds a return from a scatterer at sensor-frame (x, y, z): the beam nearest to it sees it
  // at its range. Scatterers outside the field of view are not seen.
  void add_near(double x, double y, double z, double gamma, uint32_t label) {
    const int u = row_of(std::atan2(z, std::hypot(x, y)) / kRad);
    const double az = std::atan2(y, x) / kRad;
    if (u < 0 || col_of(az) < 0) return;
    add_on_beam(u, az, std::sqrt(x * x + y * y + z * z), gamma, label);
  }

  PointCloud finish(NoiseStats* stats) {
    PointCloud out;
    NoiseStats s;
    const bool labels = in_.has_labels(), rings = in_.has_ring();
    out.reserve(in_.size() + added_.size());
    for (std::size_t i = 0; i < in_.size(); ++i) {
      if (fate_[i] == Fate::dropped) {
        ++s.dropped;
        continue;
      }
      const bool changed = fate_[i] == Fate::changed;
      const float k = range_scale_[i];
      out.push_back(in_.x[i] * k, in_.y[i] * k, in_.z[i] * k, new_intensity_[i]);
      if (rings) out.ring.push_back(in_.ring[i]);
      // A changed point loses label 0 ("original, unchanged"); any other label is the input's
      // own (a class, or an earlier model's mark) and is kept.
      const uint32_t was = labels ? in_.label[i] : kLabelOriginal;
      out.label.push_back(changed && was == kLabelOriginal ? kLabelChanged : was);
      ++s.kept;
      if (changed) ++s.changed;
    }
    s.added = added_.size();
    out.x.insert(out.x.end(), added_.x.begin(), added_.x.end());
    out.y.insert(out.y.end(), added_.y.begin(), added_.y.end());
    out.z.insert(out.z.end(), added_.z.begin(), added_.z.end());
    out.intensity.insert(out.intensity.end(), added_.intensity.begin(), added_.intensity.end());
    if (rings) out.ring.insert(out.ring.end(), added_.ring.begin(), added_.ring.end());
    out.label.insert(out.label.end(), added_.label.begin(), added_.label.end());
    if (stats) *stats = s;
    return out;
  }

 private:
  enum class Fate : uint8_t { kept, changed, dropped };

  // The projection's own rules, so a point's pixel here is the pixel project() gives it.
  int row_of(double el) const { return detail::row_of_elevation(el, g_); }
  int col_of(double az) const { return detail::col_of_azimuth(az, g_); }

  const PointCloud& in_;
  const NoiseContext& ctx_;
  const ImageGeometry& g_;
  sim::Random rng_;
  std::vector<Fate> fate_;
  std::vector<float> new_intensity_;
  std::vector<float> range_scale_;
  PointCloud added_;
};

// Beer-Lambert two-way transmission over range r with extinction alpha (1/m).
double transmission(double alpha, double r) { return std::exp(-2.0 * alpha * r); }

// Every original's intensity times its transmission; a return whose attenuated signal falls
// below the detection floor is lost. A reported intensity below twice the floor counts as twice
// the floor: the sensor did detect it, with some margin, and a zero-intensity return (common in
// 8-bit sensors) should not vanish at the first trace of rain.
void attenuate_below_floor(NoiseBuilder& b, double alpha) {
  if (!(alpha > 0.0)) return;
  const double floor = kDetectionFloor * b.imax();
  for (std::size_t i = 0; i < b.originals(); ++i) {
    const double t = transmission(alpha, b.range(i));
    if (std::max(b.intensity(i), 2.0 * floor) * t < floor)
      b.drop(i);
    else
      b.set_intensity(i, b.intensity(i) * t);
  }
}

// A medium filling part of the field of view (fog, dust): each beam for which `in_region`
// holds returns from the medium with probability p_hit, at a range drawn by `draw_range`, unless
// a real surface is nearer; originals behind a medium return are lost (first-return sensor).
template <class Region, class DrawRange, class DrawIntensity>
void add_medium(NoiseBuilder& b, double p_hit, Region in_region, DrawRange draw_range,
                DrawIntensity draw_intensity, uint32_t label) {
  if (!(p_hit > 0.0)) return;
  const ImageGeometry& g = b.geometry();
  const std::vector<float> nearest = b.nearest_per_pixel();
  std::vector<float> medium(nearest.size(), kNone);
  for (int u = 0; u < g.rows; ++u) {
    for (int v = 0; v < g.cols; ++v) {
      if (!in_region(u, v) || !b.rng().chance(p_hit)) continue;
      const double r = draw_range();
      const std::size_t p = static_cast<std::size_t>(u) * g.cols + v;
      if (!(r < nearest[p])) continue;
      medium[p] = static_cast<float>(r);
      b.add_on_beam(u, g.col_angle(v), r, draw_intensity(), label);
    }
  }
  b.drop_occluded(medium);
}

double pixels(const NoiseBuilder& b) { return static_cast<double>(b.geometry().pixels()); }

// 905 nm rain (Goodin et al. 2019; Kilic et al. 2021): loss growing with range, dim returns
// from drops near the sensor, and spray clouds on the road behind vehicles.
void rain905(NoiseBuilder& b, double s) {
  const double alpha = 0.005 * s;
  for (std::size_t i = 0; i < b.originals(); ++i) {
    if (alpha == 0.0) break;
    const double t = transmission(alpha, b.range(i));
    if (!b.rng().chance(t))
      b.drop(i);
    else
      b.set_intensity(i, b.intensity(i) * t);
  }
  const uint64_t drops = b.rng().count(0.03 * s * pixels(b));
  for (uint64_t k = 0; k < drops; ++k) {
    double r = 0.0;
    do r = 0.5 + b.rng().exponential(3.0);
    while (r > 30.0);
    b.add_anywhere(r, b.imax() * b.rng().uniform(0.0, 0.03), kLabelRainDrop);
  }
  const uint64_t clouds = b.rng().count(6.0 * s);
  const uint64_t per_cloud = b.rng().count(400.0 * s);
  for (uint64_t c = 0; c < clouds; ++c) {
    const double cx = (b.rng().chance(0.5) ? 1.0 : -1.0) * b.rng().uniform(6.0, 35.0);
    const double cy = b.rng().uniform(-6.0, 6.0);
    for (uint64_t k = 0; k < per_cloud; ++k) {
      const double x = b.rng().normal(cx, 1.2), y = b.rng().normal(cy, 0.6);
      const double z = std::abs(b.rng().normal(0.0, 0.5)) - b.sensor_height();
      b.add_near(x, y, z, b.imax() * b.rng().uniform(0.01, 0.06), kLabelSpray);
    }
  }
}

// 1550 nm rain: water absorbs 1550 nm far more than 905 nm, so density and intensity fall
// with range (Beer-Lambert, returns lost below the detection floor), and dense dim clusters
// appear near the sensor (the paper's Fig. "rain example": clustered, so Moran's I alone
// misses them; their low intensity is what the multiplier is for).
void rain1550(NoiseBuilder& b, double s) {
  attenuate_below_floor(b, 0.04 * s);
  const ImageGeometry& g = b.geometry();
  const uint64_t clusters = b.rng().count(4.0 * s);
  for (uint64_t c = 0; c < clusters; ++c) {
    const int row0 = static_cast<int>(b.rng().below(static_cast<uint64_t>(g.rows)));
    const int col0 = static_cast<int>(b.rng().below(static_cast<uint64_t>(g.cols)));
    const double centre = b.rng().uniform(2.0, 8.0);
    const int half_rows = 3;
    const int half_cols = std::max(1, static_cast<int>(b.rng().uniform(1.5, 4.0) / g.delta_az()));
    for (int u = std::max(0, row0 - half_rows); u <= std::min(g.rows - 1, row0 + half_rows); ++u) {
      for (int dv = -half_cols; dv <= half_cols; ++dv) {
        if (!b.rng().chance(0.85)) continue;
        int v = col0 + dv;
        if (g.full_circle()) v = (v % g.cols + g.cols) % g.cols;
        if (v < 0 || v >= g.cols) continue;
        b.add_on_beam(u, g.col_angle(v), centre + b.rng().normal(0.0, 0.1),
                      b.imax() * b.rng().uniform(0.0, 0.015), kLabelRainCluster);
      }
    }
  }
}

// Fog (Hahner et al. 2021): attenuation with extinction up to 0.05/m (visibility ~3/alpha =
// 60 m at severity 1) and backscatter from the fog itself, which a sensor reports as a dim return
// at 1-5 m on a fraction of its beams, hiding whatever was behind.
void fog(NoiseBuilder& b, double s) {
  attenuate_below_floor(b, 0.05 * s);
  add_medium(
      b, 0.3 * s, [](int, int) { return true; }, [&] { return b.rng().uniform(1.0, 5.0); },
      [&] { return b.imax() * b.rng().uniform(0.0, 0.02); }, kLabelFog);
}

// Falling snow (Hahner et al. 2022; WADS statistics): sparse flakes near the sensor, log-normal
// range with median 6.5 m, intensity 0 nine times in ten, and mild attenuation.
void snow(NoiseBuilder& b, double s) {
  attenuate_below_floor(b, 0.01 * s);
  const uint64_t flakes = b.rng().count(0.12 * s * pixels(b));
  for (uint64_t k = 0; k < flakes; ++k) {
    const double r = std::clamp(6.5 * std::exp(0.5 * b.rng().normal()), 1.0, b.max_range());
    const double gamma = b.rng().chance(0.9) ? 0.0 : b.imax() * b.rng().uniform(0.0, 0.01);
    b.add_anywhere(r, gamma, kLabelSnow);
  }
}

// Dust (as LISA and the paper's dust cases: a dense cloud, not a uniform medium): a 40-degree
// azimuth sector at 5-15 m, from the ground up to about 3 m at 10 m.
void dust(NoiseBuilder& b, double s) {
  if (!(s > 0.0)) return;
  const ImageGeometry& g = b.geometry();
  const double span = std::min(40.0, g.az_max_deg - g.az_min_deg);
  const double lo = b.rng().uniform(g.az_min_deg, g.az_max_deg - (g.full_circle() ? 0.0 : span));
  const double top_deg = std::atan2(3.0 - b.sensor_height(), 10.0) / kRad;
  auto in_sector = [&, lo, span, top_deg](int u, int v) {
    if (g.row_angle(u) > top_deg) return false;
    double az = g.col_angle(v);
    while (az < lo) az += 360.0;
    return az - lo <= span;
  };
  add_medium(
      b, 0.7 * s, in_sector, [&] { return b.rng().uniform(5.0, 15.0); },
      [&] { return b.imax() * b.rng().uniform(0.01, 0.08); }, kLabelDust);
}

// Electromagnetic interference (the paper's Scenario I): dim returns scattered over the whole
// field of view at uniformly random ranges, on up to 30% of the beams' worth of returns.
void emi(NoiseBuilder& b, double s) {
  const uint64_t n = b.rng().count(0.3 * s * pixels(b));
  for (uint64_t k = 0; k < n; ++k)
    b.add_anywhere(b.rng().uniform(1.0, b.max_range()), b.imax() * b.rng().uniform(0.0, 0.03),
                   kLabelEmi);
}

// A failing unit (the paper's Fig. "hardware failure"): bright returns everywhere, and the
// real points' ranges jittered (up to 0.25 m standard deviation at severity 1).
void fault(NoiseBuilder& b, double s) {
  if (!(s > 0.0)) return;
  const double sigma = 0.25 * s;
  for (std::size_t i = 0; i < b.originals(); ++i) {
    const double r = b.range(i);
    if (r > 0.0) b.scale_range(i, std::max(0.01, r + b.rng().normal(0.0, sigma)) / r);
  }
  const uint64_t n = b.rng().count(0.3 * s * pixels(b));
  for (uint64_t k = 0; k < n; ++k)
    b.add_anywhere(b.rng().uniform(1.0, b.max_range()), b.imax() * b.rng().uniform(0.85, 1.0),
                   kLabelFault);
}

Status check_inputs(const PointCloud& cloud, const NoiseSpec& spec, const NoiseContext& ctx) {
  LIDARQ_TRY(validate(ctx.geometry));
  const std::size_t n = cloud.size();
  if (cloud.y.size() != n || cloud.z.size() != n || cloud.intensity.size() != n ||
      (cloud.has_ring() && cloud.ring.size() != n) || (cloud.has_labels() && cloud.label.size() != n))
    return fail(Errc::invalid_argument, "point cloud arrays have different lengths");
  if (!std::isfinite(spec.severity) || spec.severity < 0.0 || spec.severity > 1.0)
    return fail(Errc::invalid_argument,
                fmt::format("noise severity {} must be in [0, 1]", spec.severity));
  if (!(ctx.intensity_max > 0.0) || !std::isfinite(ctx.intensity_max))
    return fail(Errc::invalid_argument,
                fmt::format("intensity_max {} must be positive", ctx.intensity_max));
  if (!(ctx.max_range_m > 1.0) || !std::isfinite(ctx.max_range_m))
    return fail(Errc::invalid_argument, fmt::format("max range {} must exceed 1 m", ctx.max_range_m));
  if (!(ctx.sensor_height_m > 0.0) || !std::isfinite(ctx.sensor_height_m))
    return fail(Errc::invalid_argument,
                fmt::format("sensor height {} must be positive", ctx.sensor_height_m));
  return {};
}

}  // namespace

Result<PointCloud> apply_noise(const PointCloud& cloud, const NoiseSpec& spec,
                               const NoiseContext& context, NoiseStats* stats) {
  LIDARQ_TRY(check_inputs(cloud, spec, context));
  // Each kind draws from its own stream, so adding a model never shifts another's numbers.
  NoiseBuilder b(cloud, context, 100 + static_cast<uint64_t>(spec.kind));
  const double s = spec.severity;
  switch (spec.kind) {
    case NoiseKind::rain905: rain905(b, s); break;
    case NoiseKind::rain1550: rain1550(b, s); break;
    case NoiseKind::fog: fog(b, s); break;
    case NoiseKind::snow: snow(b, s); break;
    case NoiseKind::dust: dust(b, s); break;
    case NoiseKind::emi: emi(b, s); break;
    case NoiseKind::fault: fault(b, s); break;
  }
  return b.finish(stats);
}

}  // namespace lidarq
