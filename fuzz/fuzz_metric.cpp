// The metric on arbitrary range images and configurations, through the reference and cpu
// scorers. Whatever the pixels hold (NaN, +-inf, denormals, huge or negative values), both
// must return a value or an Error, never crash; a returned score is finite exactly when its
// status is ok, and null otherwise. Where the image is physically plausible (ranges in
// [1 mm, 1000 m] or no return, intensities in [0, 65535]) the two must agree: same status, same
// occupied cells, Moran's I and score within float rounding of the GEMM (1e-3, relative above
// 1). Outside that domain the cpu backend's float products may overflow where the double
// reference does not, or lose precision: ranges near 1e-33 m that differ by one ulp centre to
// float denormals (found by this target), so only the invariants are checked there.

#include <cmath>
#include <cstring>

#include "cpu/cpu_scorer.hpp"
#include "fuzz_support.hpp"
#include "lidarq/scorer.hpp"

namespace {

using namespace lidarq;

// Consumes the input front to back; past its end every value reads as zero bytes.
class Bytes {
 public:
  Bytes(const uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  template <class T>
  T take() {
    T v{};
    unsigned char buf[sizeof(T)] = {};
    const std::size_t k = n_ < sizeof(T) ? n_ : sizeof(T);
    if (k > 0) std::memcpy(buf, p_, k);
    p_ += k;
    n_ -= k;
    std::memcpy(&v, buf, sizeof(T));
    return v;
  }
  std::size_t left() const { return n_; }

 private:
  const uint8_t* p_;
  std::size_t n_;
};

void require_well_formed(const FrameScore& f, const MetricConfig& config, const ImageGeometry& g) {
  const GridShape want = grid_shape(config, g);
  LIDARQ_FUZZ_REQUIRE(f.grid.rows == want.rows && f.grid.cols == want.cols &&
                      f.grid.cell_rows == want.cell_rows && f.grid.cell_cols == want.cell_cols);
  const std::size_t cells = static_cast<std::size_t>(want.cells());
  LIDARQ_FUZZ_REQUIRE(f.n.size() == cells && f.moran.size() == cells &&
                      f.multiplier.size() == cells && f.mean_intensity.size() == cells);
  int occupied = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    LIDARQ_FUZZ_REQUIRE(f.n[c] >= 0 && f.n[c] <= want.cell_pixels());
    if (f.n[c] == 0) LIDARQ_FUZZ_REQUIRE(std::isnan(f.moran[c]));
    occupied += f.n[c] > 0;
  }
  LIDARQ_FUZZ_REQUIRE(f.cells_occupied == occupied);
  if (f.status == FrameStatus::ok) {
    LIDARQ_FUZZ_REQUIRE(f.score.has_value() && std::isfinite(*f.score));
  } else {
    LIDARQ_FUZZ_REQUIRE(!f.score.has_value());
  }
  if (occupied == 0) LIDARQ_FUZZ_REQUIRE(f.status == FrameStatus::no_returns);
}

bool close(double got, double want) {
  if (std::isnan(got) || std::isnan(want)) return std::isnan(got) && std::isnan(want);
  return std::abs(got - want) <= 1e-3 * std::max(1.0, std::abs(want));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static auto reference = make_reference_scorer();
  static auto cpu = make_cpu_scorer(2);

  Bytes in(data, size);
  // Cells of 1..8 x 1..16 pixels, 1..4 of them each way: up to 32 x 64 pixels, all sizes
  // awkward ones included, and a grid the cells always divide (bad configs come from flags).
  const int a = 1 + in.take<uint8_t>() % 8, v = 1 + in.take<uint8_t>() % 4;
  const int b = 1 + in.take<uint8_t>() % 16, h = 1 + in.take<uint8_t>() % 4;
  const uint8_t flags = in.take<uint8_t>();
  ImageGeometry g;
  g.rows = a * v;
  g.cols = b * h;
  MetricConfig config;
  config.cell_rows = a;
  config.cell_cols = b;
  config.weights = flags & 1 ? Weights::uniform : Weights::inverse_square;
  config.empty_cells = flags & 2 ? EmptyCells::zero : EmptyCells::skip;
  if (flags & 4) {
    config.gamma_ref = in.take<float>();  // any float: invalid ones must be refused
    config.k = in.take<float>();
  }
  if (flags & 8) {  // a partial azimuth field of view (a forward-looking unit)
    g.az_min_deg = -60;
    g.az_max_deg = 60;
  }
  if (flags & 16) {  // uneven beams: a strictly decreasing table from the input
    double el = 10;
    for (int u = 0; u < g.rows; ++u) {
      g.row_elevation_deg.push_back(el);
      el -= 0.05 * (1 + in.take<uint8_t>() % 40);
    }
    g.el_max_deg = 10.5;
    g.el_min_deg = el;
  }
  if (flags & 32) {  // arbitrary angles: validation must refuse what is not a field of view
    g.el_max_deg = in.take<double>();
    g.el_min_deg = in.take<double>();
  }
  if (flags & 64) config.cell_cols = 1 + in.take<uint8_t>() % 70;  // may not divide

  RangeImage image = RangeImage::empty(g);
  bool plausible = true;
  for (std::size_t i = 0; i < image.range.size() && in.left() > 0; ++i) {
    const float r = in.take<float>(), s = in.take<float>();
    image.range[i] = r;
    image.intensity[i] = s;
    plausible = plausible && (!(r > 0) || (r >= 1e-3f && r <= 1000)) && !std::isnan(r) &&
                std::isfinite(s) && s >= 0 && s <= 65535;
  }
  plausible = plausible && (!config.gamma_ref || *config.gamma_ref <= 1e6);

  auto want = reference->score(image, config);
  auto got = cpu->score(image, config);
  LIDARQ_FUZZ_REQUIRE(want.ok() == got.ok());
  if (!want.ok()) {
    fuzz::require_one_line(want.error().message);
    fuzz::require_one_line(got.error().message);
    LIDARQ_FUZZ_REQUIRE(want.error().code == got.error().code);
    return 0;
  }
  require_well_formed(*want, config, g);
  require_well_formed(*got, config, g);
  LIDARQ_FUZZ_REQUIRE(want->n == got->n);
  if (!plausible) return 0;
  LIDARQ_FUZZ_REQUIRE(want->status == got->status);
  for (std::size_t c = 0; c < want->moran.size(); ++c) {
    if (!close(got->moran[c], want->moran[c]))
      std::fprintf(stderr, "cell %zu (n %d): cpu I %.17g, reference I %.17g\n", c, want->n[c],
                   got->moran[c], want->moran[c]);
    LIDARQ_FUZZ_REQUIRE(close(got->moran[c], want->moran[c]));
    LIDARQ_FUZZ_REQUIRE(close(got->multiplier[c], want->multiplier[c]));
  }
  if (want->score) LIDARQ_FUZZ_REQUIRE(close(*got->score, *want->score));
  return 0;
}
