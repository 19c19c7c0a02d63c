#include "verify.hpp"

#include <cmath>

#include <fmt/format.h>

#include "lidarq/scorer.hpp"

namespace lidarq::bench {
namespace {

std::string compare_cell(const FrameScore& got, std::size_t gc, const FrameScore& want,
                         std::size_t wc) {
  const double a = got.moran[gc], b = want.moran[wc];
  if (got.n[gc] == want.n[wc] && std::isnan(a) == std::isnan(b) &&
      (std::isnan(b) || std::abs(a - b) <= kMoranTolerance))
    return {};
  return fmt::format("n {} vs {}, I {} vs {} (|dI| {:.3g} > {})", got.n[gc], want.n[wc], a, b,
                     std::abs(a - b), kMoranTolerance);
}

// Cell (cu, cv) of `image` as an image of its own: the same pixels, row angles and column
// spacing, so the reference sees exactly the cell's weights.
RangeImage crop_cell(const RangeImage& image, const MetricConfig& config, int cu, int cv) {
  const ImageGeometry& g = image.geometry;
  ImageGeometry c;
  c.rows = config.cell_rows;
  c.cols = config.cell_cols;
  c.az_max_deg = 0.5 * c.cols * g.delta_az();
  c.az_min_deg = -c.az_max_deg;
  for (int du = 0; du < c.rows; ++du) c.row_elevation_deg.push_back(g.row_angle(cu * c.rows + du));
  c.el_max_deg = std::min(90.0, c.row_elevation_deg.front() + 1.0);
  c.el_min_deg = std::max(-90.0, c.row_elevation_deg.back() - 1.0);
  RangeImage out = RangeImage::empty(c);
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv) {
      const std::size_t px = static_cast<std::size_t>(du) * c.cols + dv;
      out.range[px] = image.range_at(cu * c.rows + du, cv * c.cols + dv);
      out.intensity[px] = image.intensity_at(cu * c.rows + du, cv * c.cols + dv);
    }
  return out;
}

}  // namespace

std::string compare_frames(const FrameScore& got, const FrameScore& want) {
  if (got.n.size() != want.n.size())
    return fmt::format("{} cells vs {}", got.n.size(), want.n.size());
  for (std::size_t c = 0; c < want.n.size(); ++c)
    if (auto m = compare_cell(got, c, want, c); !m.empty()) return fmt::format("cell {}: {}", c, m);
  return {};
}

std::string compare_sampled_cells(const RangeImage& image, const MetricConfig& config,
                                  const FrameScore& got, int samples) {
  auto reference = make_reference_scorer();
  MetricConfig one_cell = config;
  const int cells = got.grid.cells();
  for (int s = 0; s < samples && s < cells; ++s) {
    // Evenly spread, odd stride so that rows and columns both vary.
    const int c = static_cast<int>((static_cast<int64_t>(s) * 2 * cells / samples + s) % cells);
    const int cu = c / got.grid.cols, cv = c % got.grid.cols;
    auto want = reference->score(crop_cell(image, config, cu, cv), one_cell);
    if (!want) return "reference: " + want.error().message;
    if (auto m = compare_cell(got, static_cast<std::size_t>(c), *want, 0); !m.empty())
      return fmt::format("cell {} (row {}, col {}): {}", c, cu, cv, m);
  }
  return {};
}

}  // namespace lidarq::bench
