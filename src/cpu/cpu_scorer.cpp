// The cpu scorer. All cells of a row band share one weight matrix Wm (band_weights.hpp), so a
// band's numerators z' Wm z are the column dot products of Z and L Z, L the strictly lower
// triangle of Wm (z' Wm z = 2 z' L z): one float triangular GEMM per chunk of cells instead of
// a pair loop per cell, half the flops of Wm Z. Cells too sparse for a GEMM column to pay are
// visited pair by pair, and the weight sums of full or nearly full cells come from the band's
// row sums, so only cells in between add a mask column to the GEMM.

#include "cpu/cpu_scorer.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <limits>

#include "core/image_checks.hpp"
#include "cpu/band_weights.hpp"
#include "cpu/cell_sums.hpp"
#include "cpu/lower_product.hpp"
#include "cpu/thread_pool.hpp"
#include "lidarq/sync_scorer.hpp"

namespace lidarq {
namespace cpu {
namespace {

// A cell's pairs are summed directly, not in the GEMM, when n^2 <= kDirectShare * p^2: a GEMM
// column costs p^2 / 2 multiply-adds at about 60 a cycle, a direct pair a scalar load and two
// adds at about 2 cycles, and a direct cell saves two columns. The same bound decides when W
// comes from the row sums rather than a mask column (k^2 / 2 pairs for k pixels without a
// return, one column saved). Measured on KITTI frames, 8x64 cells.
constexpr double kDirectShare = 1.0 / 32.0;

// Cells per work item: enough items to keep every worker busy, enough columns for the GEMM to
// run near its peak.
constexpr int kMinChunk = 16;
constexpr int kMaxChunk = 64;

// A cell whose I waits for the chunk's GEMM.
struct Pending {
  FrameScore* frame;
  int cell;
  int n;
  int z_col;
  int mask_col;  // -1: weight_sum already known
  double weight_sum;
  double den;
};

// Per-worker buffers, grown to the largest chunk seen and then reused.
struct Scratch {
  std::vector<float> z, y;
  std::vector<Pending> pending;
  PixelList pixels;
  LowerProduct lower{2 * kMaxChunk};  // a chunk's cells, each with at most a mask column
};

class CpuScorer final : public SyncScorer {
 public:
  explicit CpuScorer(int threads) : pool_(threads), scratch_(static_cast<std::size_t>(pool_.size())) {}

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    LIDARQ_TRY(check_image(image, config));
    FrameScore frame;
    score_run(std::span(&image, 1), config, &frame);
    return frame;
  }

  // score_run assigns the vectors, so a kept result is refilled in the storage it has.
  Status score_into(const RangeImage& image, const MetricConfig& config, FrameScore& out) override {
    LIDARQ_TRY(check_image(image, config));
    out.score.reset();
    score_run(std::span(&image, 1), config, &out);
    return {};
  }

  Result<std::vector<FrameScore>> score_batch(std::span<const RangeImage> images,
                                              const MetricConfig& config) override {
    for (const RangeImage& image : images) LIDARQ_TRY(check_image(image, config));
    std::vector<FrameScore> out(images.size());
    // Frames of one geometry share their bands' GEMMs; a batch of mixed geometries is scored
    // run by run.
    for (std::size_t first = 0, last = 0; first < images.size(); first = last) {
      last = first + 1;
      while (last < images.size() && same_geometry(images[last].geometry, images[first].geometry))
        ++last;
      score_run(images.subspan(first, last - first), config, out.data() + first);
    }
    return out;
  }

  Backend backend() const override { return Backend::cpu; }
  std::string device() const override { return "cpu"; }

 private:
  void score_run(std::span<const RangeImage> images, const MetricConfig& config, FrameScore* out);
  void score_chunk(std::span<const RangeImage> images, const MetricConfig& config,
                   const BandWeights* weights, int band, int first, int last, FrameScore* out,
                   Scratch& s);

  ThreadPool pool_;
  WeightCache cache_;
  std::vector<Scratch> scratch_;
};

void CpuScorer::score_run(std::span<const RangeImage> images, const MetricConfig& config,
                          FrameScore* out) {
  const GridShape grid = grid_shape(config, images[0].geometry);
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t f = 0; f < images.size(); ++f) {
    out[f].grid = grid;
    out[f].n.assign(static_cast<std::size_t>(grid.cells()), 0);
    out[f].moran.assign(static_cast<std::size_t>(grid.cells()), nan);
    out[f].multiplier.assign(static_cast<std::size_t>(grid.cells()), 1.0);
    out[f].mean_intensity.assign(static_cast<std::size_t>(grid.cells()), nan);
  }
  const std::vector<const BandWeights*>* bands = nullptr;
  if (config.weights == Weights::inverse_square)
    bands = &cache_.bands(images[0].geometry, config, pool_);

  // Column space of a band: cell h of frame f is column f * H + h.
  const int columns = static_cast<int>(images.size()) * grid.cols;
  const int wanted_items = 4 * pool_.size();
  const int chunk = std::min(
      columns, std::clamp((grid.rows * columns + wanted_items - 1) / wanted_items, kMinChunk,
                          kMaxChunk));
  const int chunks_per_band = (columns + chunk - 1) / chunk;
  pool_.run(grid.rows * chunks_per_band, [&](int item, int worker) {
    const int band = item / chunks_per_band;
    const int first = (item % chunks_per_band) * chunk;
    score_chunk(images, config, bands ? (*bands)[static_cast<std::size_t>(band)] : nullptr, band,
                first, std::min(first + chunk, columns), out, scratch_[static_cast<std::size_t>(worker)]);
  });
  for (std::size_t f = 0; f < images.size(); ++f) finish_frame(out[f], config);
}

void CpuScorer::score_chunk(std::span<const RangeImage> images, const MetricConfig& config,
                            const BandWeights* weights, int band, int first, int last,
                            FrameScore* out, Scratch& s) {
  const GridShape& grid = out[0].grid;
  const int p = grid.cell_pixels();
  const double direct_limit = kDirectShare * p * p;
  if (weights && weights->has_matrix()) {  // GEMM columns; cells without a matrix need none
    const std::size_t need = static_cast<std::size_t>(p) * 2 * static_cast<std::size_t>(last - first);
    if (s.z.size() < need) {
      s.z.resize(need);
      s.y.resize(need);
    }
  }
  s.pending.clear();
  int columns = 0;

  for (int c = first; c < last; ++c) {
    const int f = c / grid.cols, h = c % grid.cols;
    const RangeImage& image = images[static_cast<std::size_t>(f)];
    FrameScore& frame = out[f];
    const int cell = band * grid.cols + h;
    const std::size_t corner =
        static_cast<std::size_t>(band) * grid.cell_rows * image.cols() + static_cast<std::size_t>(h) * grid.cell_cols;
    const CellView view{image.range.data() + corner, image.intensity.data() + corner, image.cols(),
                        grid.cell_rows, grid.cell_cols};
    const CellStats st = cell_stats(view);
    frame.n[static_cast<std::size_t>(cell)] = st.n;
    if (st.n == 0) continue;  // NaN, K = 1, as initialised
    frame.mean_intensity[static_cast<std::size_t>(cell)] = st.mean_intensity;
    frame.multiplier[static_cast<std::size_t>(cell)] = intensity_multiplier(st.mean_intensity, config);
    double& moran = frame.moran[static_cast<std::size_t>(cell)];

    if (!weights || st.n <= 2 || st.all_equal) {
      // Uniform weights: sum_{i != j} z_i z_j = (sum z)^2 - sum z^2 = -sum z^2 and W = n(n-1),
      // so I = -1/(n-1) without visiting a pair; the special cases need no pairs either.
      const double den = st.n > 2 && !st.all_equal ? centred_sum_squares(view, st.mean_range) : 0.0;
      moran = moran_from_sums(st.n, -den, static_cast<double>(st.n) * (st.n - 1), den, st.all_equal);
      continue;
    }
    const double n2 = static_cast<double>(st.n) * st.n;
    if (!weights->has_matrix() || n2 <= direct_limit) {
      const double den = valid_pixels(view, st.mean_range, s.pixels);
      const PairSums sums = direct_pairs(*weights, s.pixels);
      moran = moran_from_sums(st.n, sums.numerator, sums.weight_sum, den, false);
      continue;
    }
    Pending pend{&frame, cell, st.n, columns++, -1, weights->total, 0.0};
    pend.den = centred_column(view, st.mean_range, s.z.data() + static_cast<std::ptrdiff_t>(pend.z_col) * p);
    const int k = p - st.n;
    if (k > 0) {
      if (static_cast<double>(k) * k <= direct_limit) {
        invalid_pixels(view, s.pixels);
        pend.weight_sum = weight_sum_without(*weights, s.pixels);
      } else {
        pend.mask_col = columns++;
        mask_column(view, s.z.data() + static_cast<std::ptrdiff_t>(pend.mask_col) * p);
      }
    }
    s.pending.push_back(pend);
  }
  if (columns == 0) return;

  s.lower.run(weights->matrix, s.z.data(), s.y.data(), columns);
  for (const Pending& pend : s.pending) {
    auto col = [&](const std::vector<float>& m, int j) { return m.data() + static_cast<std::ptrdiff_t>(j) * p; };
    const double numerator = 2.0 * dot_double(col(s.z, pend.z_col), col(s.y, pend.z_col), p);
    const double weight_sum = pend.mask_col < 0
                                  ? pend.weight_sum
                                  : 2.0 * dot_double(col(s.z, pend.mask_col), col(s.y, pend.mask_col), p);
    pend.frame->moran[static_cast<std::size_t>(pend.cell)] =
        moran_from_sums(pend.n, numerator, weight_sum, pend.den, false);
  }
}

}  // namespace
}  // namespace cpu

std::unique_ptr<Scorer> make_cpu_scorer(int threads) { return std::make_unique<cpu::CpuScorer>(threads); }

}  // namespace lidarq
