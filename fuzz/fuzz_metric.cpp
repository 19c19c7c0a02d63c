// The metric on arbitrary range images and configurations, through the reference, cpu and
// vulkan scorers (lavapipe under tools/fuzz.sh, validation layer on). Whatever the pixels hold
// (NaN, +-inf, denormals, huge or negative values), every backend must return a value or the
// same kind of Error, never crash, and a returned score is finite exactly when its status is
// ok. On every input the three agree on the status, each cell's n and each cell's state (empty,
// non-finite, finite: core/agreement.hpp): ranges outside [kMinRange, kMaxRange] and corrupt
// intensities are defined the same way everywhere (docs/METRIC.md), so no input may part them.
// Values (I, K, the mean intensity, the score) are compared within docs/METRIC.md §6's
// tolerances for arbitrary images where the intensities are physical ([0, 65535]) and the
// field of view is not an arbitrary pair of doubles: outside that, float32 sums of mixed-sign
// intensities or angles a few ulps apart lose digits the double reference keeps.
// Vulkan's own refusal (a plan beyond the device's limits) is allowed; a Vulkan validation
// message is a finding. A flag bit takes each pixel from a palette of special values (band
// edges, NaN, infinities, denormals, 2^24) rather than raw floats, which rarely hit them.

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "core/agreement.hpp"
#include "cpu/cpu_scorer.hpp"
#include "fuzz_support.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/validation_log.hpp"
#include "vulkan/vulkan_scorer.hpp"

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

// docs/METRIC.md §6, "arbitrary images": looser than on real frames, where cells are smooth.
constexpr Tolerances kFuzzTolerances{1e-3, 1e-3, 1e-4, 1e-5};

// Special values a pixel may take in palette mode (flag 128): the band's edges and just past
// them, the float extremes, NaN, and plain ranges and intensities.
constexpr float kPalette[] = {0.0f, -0.0f, 1e-3f, 9.99e-4f, 1e5f, 100000.01f, 1e-40f, 1e-30f,
                              1e20f, 3.4e38f, -1.0f, std::numeric_limits<float>::infinity(),
                              -std::numeric_limits<float>::infinity(),
                              std::numeric_limits<float>::quiet_NaN(), 16777216.0f, 1e31f,
                              0.9f, 0.3f, 1.0f, 2.5f, 7.0f, 10.0f, 10.001f, 55.5f, 120.0f,
                              0.05f, 0.01f, 1000.0f, 65535.0f, 12.0f, 3.0f, 0.5f};

// Fails the input on a disagreement in kind (when `kinds`) or beyond the tolerances (when
// `values`), printing it.
void require_agree(const FrameScore& want, const FrameScore& got, const MetricConfig& config,
                   const char* backend, bool kinds, bool values) {
  bool failed = false;
  for (const Disagreement& d : disagreements(want, got, config, kFuzzTolerances)) {
    if (d.in_value ? !values : !kinds) continue;
    std::fprintf(stderr, "%s vs reference: %s\n", backend, d.what.c_str());
    failed = true;
  }
  LIDARQ_FUZZ_REQUIRE(!failed);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static auto reference = make_reference_scorer();
  static auto cpu = make_cpu_scorer(2);
  static auto log = std::make_shared<ValidationLog>();
  static auto vulkan = [] {
    ScorerOptions options;
    options.validation = log;
    auto v = make_vulkan_scorer(options, {});
    if (!v) {
      std::fprintf(stderr, "fuzz_metric: no Vulkan device: %s\n", v.error().message.c_str());
      std::abort();
    }
    return std::move(v).value();
  }();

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
  bool plausible = true, physical_angles = true;
  if (flags & 32) {  // arbitrary angles: validation must refuse what is not a field of view
    g.el_max_deg = in.take<double>();
    g.el_min_deg = in.take<double>();
    physical_angles = false;  // rows 1e-300 degrees apart: float angles are not double angles
  }
  if (flags & 64) config.cell_cols = 1 + in.take<uint8_t>() % 70;  // may not divide

  RangeImage image = RangeImage::empty(g);
  const bool palette = flags & 128;
  for (std::size_t i = 0; i < image.range.size() && in.left() > 0; ++i) {
    float r, s;
    if (palette) {
      const auto code = in.take<uint8_t>();
      r = kPalette[code % 32];
      s = kPalette[(code / 32 * 3 + 10) % 32];  // -1, NaN, 0.9, 2.5, 10.001, 0.05, 65535, 0.5
    } else {
      r = in.take<float>();
      s = in.take<float>();
    }
    image.range[i] = r;
    image.intensity[i] = s;
    // Any range is defined (outside the band it is no return); intensities must be physical
    // for values to be compared.
    plausible = plausible && (!valid_range(r) || (s >= 0 && s <= 65535));
  }
  plausible = plausible && physical_angles &&
              (!config.gamma_ref || (*config.gamma_ref >= 1e-3 && *config.gamma_ref <= 1e6));

  auto want = reference->score(image, config);
  auto got = cpu->score(image, config);
  auto dev = vulkan->score(image, config);
  for (const auto& m : log->messages()) std::fprintf(stderr, "Vulkan validation: %s\n", m.c_str());
  LIDARQ_FUZZ_REQUIRE(log->messages().empty());
  LIDARQ_FUZZ_REQUIRE(want.ok() == got.ok());
  if (!want.ok()) {
    fuzz::require_one_line(want.error().message);
    fuzz::require_one_line(got.error().message);
    LIDARQ_FUZZ_REQUIRE(want.error().code == got.error().code);
    LIDARQ_FUZZ_REQUIRE(!dev.ok() && dev.error().code == want.error().code);
    return 0;
  }
  require_well_formed(*want, config, g);
  require_well_formed(*got, config, g);
  LIDARQ_FUZZ_REQUIRE(want->n == got->n);
  require_agree(*want, *got, config, "cpu", physical_angles, plausible);
  if (!dev.ok()) {
    // Only the device's own limits may refuse a frame the host scores.
    fuzz::require_one_line(dev.error().message);
    LIDARQ_FUZZ_REQUIRE(dev.error().code == Errc::unsupported);
    return 0;
  }
  require_well_formed(*dev, config, g);
  LIDARQ_FUZZ_REQUIRE(want->n == dev->n);
  require_agree(*want, *dev, config, "vulkan", physical_angles, plausible);
  return 0;
}
