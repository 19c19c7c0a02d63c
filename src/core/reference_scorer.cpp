// The oracle: Moran's I per cell computed straight from its definition in double precision,
// every ordered pair (i, j != i) visited explicitly. Slow (O(n^2) per cell) and obviously right;
// every other path is tested against it.

#include <Eigen/Core>
#include <algorithm>
#include <limits>

#include "core/image_checks.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/sync_scorer.hpp"

namespace lidarq {
namespace {

class ReferenceScorer final : public SyncScorer {
 public:
  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    LIDARQ_TRY(check_image(image, config));
    const ImageGeometry& g = image.geometry;
    FrameScore frame;
    frame.grid = grid_shape(config, g);
    const int cells = frame.grid.cells();
    frame.n.assign(cells, 0);
    frame.moran.assign(cells, 0.0);
    frame.multiplier.assign(cells, 1.0);
    frame.mean_intensity.assign(cells, 0.0);

    for (int cu = 0; cu < frame.grid.rows; ++cu) {
      for (int cv = 0; cv < frame.grid.cols; ++cv) {
        const int c = cu * frame.grid.cols + cv;
        // The cell's valid pixels: their angles, ranges and intensities.
        std::vector<double> el, az, r, gamma;
        for (int u = cu * config.cell_rows; u < (cu + 1) * config.cell_rows; ++u) {
          for (int v = cv * config.cell_cols; v < (cv + 1) * config.cell_cols; ++v) {
            if (!valid_range(image.range_at(u, v))) continue;
            el.push_back(g.row_angle(u));
            az.push_back(g.col_angle(v));
            r.push_back(image.range_at(u, v));
            gamma.push_back(image.intensity_at(u, v));
          }
        }
        const auto n = static_cast<int64_t>(r.size());
        frame.n[c] = static_cast<int32_t>(n);
        if (n == 0) {
          frame.moran[c] = moran_from_sums(0, 0, 0, 0, false);
          frame.mean_intensity[c] = std::numeric_limits<double>::quiet_NaN();
          continue;
        }
        const Eigen::Map<const Eigen::VectorXd> rv(r.data(), n);
        const Eigen::VectorXd z = rv.array() - rv.mean();
        double numerator = 0.0, weight_sum = 0.0;
        for (int64_t i = 0; i < n; ++i) {
          for (int64_t j = 0; j < n; ++j) {
            if (i == j) continue;
            double w = 1.0;
            if (config.weights == Weights::inverse_square) {
              const double daz = az[i] - az[j], del = el[i] - el[j];
              w = 1.0 / (daz * daz + del * del);
            }
            numerator += w * z[i] * z[j];
            weight_sum += w;
          }
        }
        const bool all_equal = rv.maxCoeff() == rv.minCoeff();
        frame.moran[c] = moran_from_sums(n, numerator, weight_sum, z.squaredNorm(), all_equal);
        // A corrupt intensity (NaN, infinite, beyond kMaxIntensity) has no mean to give.
        const bool corrupt = std::any_of(gamma.begin(), gamma.end(), [](double x) {
          return !valid_intensity(static_cast<float>(x));
        });
        frame.mean_intensity[c] = corrupt ? std::numeric_limits<double>::quiet_NaN()
                                          : Eigen::Map<const Eigen::VectorXd>(gamma.data(), n).mean();
        frame.multiplier[c] = intensity_multiplier(frame.mean_intensity[c], config);
      }
    }
    finish_frame(frame, config);
    return frame;
  }

  Backend backend() const override { return Backend::reference; }
  std::string device() const override { return "cpu"; }
};

}  // namespace

std::unique_ptr<Scorer> make_reference_scorer() { return std::make_unique<ReferenceScorer>(); }

}  // namespace lidarq
