#include "naive_scorer.hpp"

#include <limits>
#include <vector>

#include "cpu/thread_pool.hpp"
#include "lidarq/sync_scorer.hpp"

namespace lidarq::bench {
namespace {

class NaiveScorer final : public SyncScorer {
 public:
  explicit NaiveScorer(int threads) : pool_(threads), scratch_(static_cast<std::size_t>(pool_.size())) {}

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    LIDARQ_TRY(validate(config, image.geometry));
    const ImageGeometry& g = image.geometry;
    FrameScore frame;
    frame.grid = grid_shape(config, g);
    const auto cells = static_cast<std::size_t>(frame.grid.cells());
    frame.n.assign(cells, 0);
    frame.moran.assign(cells, std::numeric_limits<double>::quiet_NaN());
    frame.multiplier.assign(cells, 1.0);
    frame.mean_intensity.assign(cells, std::numeric_limits<double>::quiet_NaN());
    const auto daz = static_cast<float>(g.delta_az());
    std::vector<float> el_of_row(static_cast<std::size_t>(g.rows));
    for (int u = 0; u < g.rows; ++u) el_of_row[static_cast<std::size_t>(u)] = static_cast<float>(g.row_angle(u));

    // One cell per item, on whichever worker is free: with one worker, the paper's loop as
    // written; with every core, the same loop parallel over cells (its natural scheme).
    pool_.run(frame.grid.cells(), [&](int item, int worker) {
      const int cu = item / frame.grid.cols, cv = item % frame.grid.cols;
      Scratch& sc = scratch_[static_cast<std::size_t>(worker)];
      sc.el.clear(), sc.col.clear(), sc.r.clear();
      double range_sum = 0.0, intensity_sum = 0.0;
      for (int u = cu * config.cell_rows; u < (cu + 1) * config.cell_rows; ++u)
        for (int v = cv * config.cell_cols; v < (cv + 1) * config.cell_cols; ++v) {
          const float r = image.range_at(u, v);
          if (!(r > 0.0f)) continue;
          sc.el.push_back(el_of_row[static_cast<std::size_t>(u)]);
          sc.col.push_back(static_cast<float>(v) * daz);
          sc.r.push_back(r);
          range_sum += r;
          intensity_sum += image.intensity_at(u, v);
        }
      const int n = static_cast<int>(sc.r.size());
      const std::size_t c = static_cast<std::size_t>(cu * frame.grid.cols + cv);
      frame.n[c] = n;
      if (n == 0) return;
      const auto mean = static_cast<float>(range_sum / n);
      double numerator = 0.0, weight_sum = 0.0, den = 0.0;
      bool all_equal = true;
      for (int i = 0; i < n; ++i) {
        const float zi = sc.r[i] - mean;
        float row_num = 0.0f, row_w = 0.0f;
        for (int j = 0; j < n; ++j) {
          if (i == j) continue;
          float w = 1.0f;
          if (config.weights == Weights::inverse_square) {
            const float da = sc.col[i] - sc.col[j], de = sc.el[i] - sc.el[j];
            w = 1.0f / (da * da + de * de);
          }
          row_num += w * (sc.r[j] - mean);
          row_w += w;
        }
        numerator += static_cast<double>(zi) * row_num;
        weight_sum += row_w;
        den += static_cast<double>(zi) * zi;
        all_equal = all_equal && sc.r[i] == sc.r[0];
      }
      frame.moran[c] = moran_from_sums(n, numerator, weight_sum, den, all_equal);
      frame.mean_intensity[c] = intensity_sum / n;
      frame.multiplier[c] = intensity_multiplier(frame.mean_intensity[c], config);
    });
    finish_frame(frame, config);
    return frame;
  }

  // The reference definition, only slower: no backend of its own.
  Backend backend() const override { return Backend::reference; }
  std::string device() const override { return "cpu"; }

 private:
  struct Scratch {
    std::vector<float> el, col, r;  // the current cell's valid pixels
  };
  cpu::ThreadPool pool_;
  std::vector<Scratch> scratch_;  // per worker
};

}  // namespace

std::unique_ptr<Scorer> make_naive_scorer(int threads) { return std::make_unique<NaiveScorer>(threads); }

}  // namespace lidarq::bench
