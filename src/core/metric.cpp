#include "lidarq/metric.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace lidarq {

const char* to_string(Weights w) {
  return w == Weights::uniform ? "uniform" : "inverse-square";
}
const char* to_string(EmptyCells e) { return e == EmptyCells::zero ? "zero" : "skip"; }
const char* to_string(IntensityMode m) {
  return m == IntensityMode::directional ? "directional" : "paper";
}
const char* to_string(FrameStatus s) {
  switch (s) {
    case FrameStatus::ok: return "ok";
    case FrameStatus::no_returns: return "no_returns";
    case FrameStatus::non_finite: return "non_finite";
  }
  return "unknown";
}

std::optional<Weights> parse_weights(const std::string& s) {
  if (s == "inverse-square") return Weights::inverse_square;
  if (s == "uniform") return Weights::uniform;
  return std::nullopt;
}
std::optional<EmptyCells> parse_empty_cells(const std::string& s) {
  if (s == "skip") return EmptyCells::skip;
  if (s == "zero") return EmptyCells::zero;
  return std::nullopt;
}
std::optional<IntensityMode> parse_intensity_mode(const std::string& s) {
  if (s == "paper") return IntensityMode::paper;
  if (s == "directional") return IntensityMode::directional;
  return std::nullopt;
}

// K <= e^50 stays far inside float range on the device (the deficit is at most 1), so every
// backend agrees on a finite K * I; beyond it K is no longer a useful weight anyway.
constexpr double kMaxK = 50.0;
// gamma_ref travels to the device as a float: within these bounds it is a normal float and
// (gamma_ref - mean) / gamma_ref is never 0/0 or inf/inf for a valid mean intensity
// (|mean| <= kMaxIntensity), so every backend finds the same K. Any sensor's scale lies inside.
constexpr double kMinGammaRef = 1e-30;
constexpr double kMaxGammaRef = 1e30;

Status validate(const MetricConfig& c, const ImageGeometry& g) {
  LIDARQ_TRY(validate(g));
  if (c.cell_rows <= 0 || c.cell_cols <= 0)
    return fail(Errc::invalid_argument,
                fmt::format("cell size {}x{} must be positive", c.cell_rows, c.cell_cols));
  if (g.rows % c.cell_rows != 0 || g.cols % c.cell_cols != 0)
    return fail(Errc::invalid_argument,
                fmt::format("cell size {}x{} does not divide the {}x{} image", c.cell_rows,
                            c.cell_cols, g.rows, g.cols));
  if (c.gamma_ref && !(*c.gamma_ref >= kMinGammaRef && *c.gamma_ref <= kMaxGammaRef))
    return fail(Errc::invalid_argument,
                fmt::format("gamma-ref must be a number > 0 within [{:g}, {:g}], got {}",
                            kMinGammaRef, kMaxGammaRef, *c.gamma_ref));
  if (!(std::isfinite(c.k) && c.k >= 0 && c.k <= kMaxK))
    return fail(Errc::invalid_argument,
                fmt::format("k must be a number in [0, {}], got {}", kMaxK, c.k));
  return {};
}

GridShape grid_shape(const MetricConfig& c, const ImageGeometry& g) {
  return GridShape{g.rows / c.cell_rows, g.cols / c.cell_cols, c.cell_rows, c.cell_cols};
}

double moran_from_sums(int64_t n, double numerator, double weight_sum, double denominator,
                       bool all_equal) {
  if (n <= 0) return std::numeric_limits<double>::quiet_NaN();
  if (n <= 2) return -1.0;
  // A patch at one range is perfectly clustered. A denominator that is not positive although
  // the ranges differ can only come from underflow of differences far below any sensor's
  // resolution: the patch is constant for every purpose.
  if (all_equal || !(denominator > 0)) return 1.0;
  return (static_cast<double>(n) / weight_sum) * (numerator / denominator);
}

double intensity_multiplier(double mean_intensity, const MetricConfig& c) {
  if (!c.gamma_ref) return 1.0;
  if (std::isnan(mean_intensity)) return mean_intensity;
  const double g = *c.gamma_ref;
  // Clamped to [0, 1]: a negative mean intensity is not physical and counts as zero.
  const double deficit = std::clamp((g - mean_intensity) / g, 0.0, 1.0);
  return std::exp(c.k * deficit);
}

double combine(double moran, double multiplier, IntensityMode mode) {
  // The paper's K * I rewards a dim cell whose ranges are clustered (I > 0): low-intensity snow,
  // fog or 1550 nm rain clusters would raise the score. Dividing there instead makes a deficit
  // of intensity always push toward "anomalous"; both branches give 0 at I = 0 (continuous).
  if (mode == IntensityMode::directional && moran >= 0) return moran / multiplier;
  return multiplier * moran;
}

void finish_frame(FrameScore& f, const MetricConfig& c) {
  f.cells_occupied = 0;
  double sum = 0.0;
  bool finite = true;
  for (std::size_t i = 0; i < f.n.size(); ++i) {
    if (f.n[i] <= 0) continue;
    ++f.cells_occupied;
    const double v = combine(f.moran[i], f.multiplier[i], c.intensity);
    finite = finite && std::isfinite(v);
    sum += v;
  }
  if (f.cells_occupied == 0) {
    f.status = FrameStatus::no_returns;
    f.score.reset();
  } else if (!finite) {
    f.status = FrameStatus::non_finite;
    f.score.reset();
  } else {
    f.status = FrameStatus::ok;
    const int denom = c.empty_cells == EmptyCells::zero ? f.grid.cells() : f.cells_occupied;
    f.score = sum / denom;
  }
}

}  // namespace lidarq
