// Two parallel passes: per chunk of points, where each lands (core/fast_projection.hpp); per
// band of rows, nearest-wins over every point in input order, so the winner of a pixel is the
// one the sequential definition picks (the first of the nearest) whatever the thread count.

#include "lidarq/projector.hpp"

#include <algorithm>
#include <bit>
#include <optional>
#include <vector>

#include "core/fast_projection.hpp"
#include "core/project_points.hpp"
#include "cpu/thread_pool.hpp"

namespace lidarq {

namespace {

constexpr std::size_t kChunkPoints = 16384;
// Below this a frame is projected on the calling thread: waking workers would cost more.
constexpr std::size_t kParallelPoints = 32768;

bool same_geometry(const ImageGeometry& a, const ImageGeometry& b) {
  return a.rows == b.rows && a.cols == b.cols && a.el_max_deg == b.el_max_deg &&
         a.el_min_deg == b.el_min_deg && a.az_min_deg == b.az_min_deg &&
         a.az_max_deg == b.az_max_deg && a.row_elevation_deg == b.row_elevation_deg;
}

}  // namespace

struct Projector::Impl {
  explicit Impl(int threads) : pool(threads) {}

  cpu::ThreadPool pool;
  // The plan of the last geometry (and mapping), kept while frames share it.
  ImageGeometry geometry;
  std::optional<RingMapping> rings;
  std::optional<detail::FastProjection> plan;
  std::vector<int32_t> code;
  std::vector<float> range, az, el;
  std::vector<detail::ClassifyCounts> chunk_counts;
  std::vector<uint64_t> band_filled;
  uint64_t exact = 0;
  std::size_t points = 0;  // of the last frame (code, range, az and el may hold more)

  void prepare(const ImageGeometry& g, const RingMapping* r) {
    const bool same_rings = r ? rings && rings->ring_to_row == r->ring_to_row : !rings;
    if (plan && same_geometry(geometry, g) && same_rings) return;
    plan.reset();
    geometry = g;
    if (r) rings = *r;
    else rings.reset();
    plan.emplace(geometry, rings ? &*rings : nullptr);
  }
};

Projector::Projector(int threads) : impl_(std::make_unique<Impl>(threads)) {}
Projector::~Projector() = default;

uint64_t Projector::exact_points() const { return impl_->exact; }

PointLanding Projector::last_landing() const {
  const Impl& m = *impl_;
  PointLanding out;
  out.code = {m.code.data(), m.points};
  out.azimuth_rad = {m.az.data(), m.points};
  out.elevation_rad = {m.el.data(), m.points};
  out.cols = m.geometry.cols;
  out.rows_from_rings = m.rings.has_value();
  return out;
}

Status Projector::project(const PointCloud& cloud, const ImageGeometry& geometry,
                          const RingMapping* rings, RangeImage& out, ProjectionStats* stats) {
  Impl& m = *impl_;
  m.points = 0;
  LIDARQ_TRY(detail::check_inputs(cloud, geometry, rings));
  m.prepare(geometry, rings);
  const std::size_t n = cloud.size();
  // Growing only: a frame no larger than the largest so far touches no allocator.
  if (m.code.size() < n) {
    m.code.resize(n);
    m.range.resize(n);
    m.az.resize(n);
    m.el.resize(n);
  }
  const bool parallel = n >= kParallelPoints && m.pool.size() > 1;
  const int chunks = static_cast<int>((n + kChunkPoints - 1) / kChunkPoints);
  m.chunk_counts.assign(static_cast<std::size_t>(chunks), {});
  auto classify = [&](int c, int) {
    const std::size_t begin = static_cast<std::size_t>(c) * kChunkPoints;
    const std::size_t end = std::min(n, begin + kChunkPoints);
    m.chunk_counts[static_cast<std::size_t>(c)] =
        m.plan->classify(cloud, begin, end, m.code.data(), m.range.data(), m.az.data(),
                         m.el.data());
  };
  if (parallel) m.pool.run(chunks, classify);
  else for (int c = 0; c < chunks; ++c) classify(c, 0);

  out.geometry = geometry;
  const auto pixels = static_cast<std::size_t>(geometry.pixels());
  out.range.resize(pixels);
  out.intensity.resize(pixels);
  const bool has_intensity = cloud.intensity.size() == n;
  // One band per worker: each band reads every point's code, so more bands than workers
  // would only repeat that pass.
  const int bands = parallel ? std::min(m.pool.size(), geometry.rows) : 1;
  m.band_filled.assign(static_cast<std::size_t>(bands), 0);
  auto scatter = [&](int b, int) {
    const auto lo = static_cast<int32_t>(static_cast<int64_t>(geometry.rows) * b / bands *
                                         geometry.cols);
    const auto hi = static_cast<int32_t>(static_cast<int64_t>(geometry.rows) * (b + 1) /
                                         bands * geometry.cols);
    float* range = out.range.data();
    float* intensity = out.intensity.data();
    std::fill(range + lo, range + hi, 0.0f);
    std::fill(intensity + lo, intensity + hi, 0.0f);
    const int32_t* code = m.code.data();
    const float* g = has_intensity ? cloud.intensity.data() : nullptr;
    // Without branches on the data (a pixel met before or not is a coin toss the branch
    // predictor loses): a stored range is a positive float, so its bits order as it does, and
    // with an empty pixel's 0 taken as the largest value one unsigned comparison decides. A
    // pixel's first point and a nearer one are stored; a farther one, or a tie, rewrites what
    // is there (nearest-wins in input order).
    const float* r = m.range.data();
    const auto span = static_cast<uint32_t>(hi - lo);
    uint64_t filled = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const int32_t p = code[i];
      if (static_cast<uint32_t>(p - lo) >= span) continue;  // another band's, or no pixel
      const auto ri = std::bit_cast<uint32_t>(r[i]);
      const auto old = std::bit_cast<uint32_t>(range[p]);
      const uint32_t ceiling = old - 1u;  // 0 (empty) wraps to the largest
      const bool take = ri <= ceiling;
      filled += old == 0u;
      range[p] = std::bit_cast<float>(take ? ri : old);
      if (g) intensity[p] = take ? g[i] : intensity[p];
    }
    m.band_filled[static_cast<std::size_t>(b)] = filled;
  };
  if (parallel) m.pool.run(bands, scatter);
  else scatter(0, 0);

  m.points = n;
  ProjectionStats s;
  s.points_in = n;
  m.exact = 0;
  for (const auto& c : m.chunk_counts) {
    s.points_used += c.used;
    s.out_of_fov += c.out_of_fov;
    s.invalid += c.invalid;
    m.exact += c.exact;
  }
  for (uint64_t f : m.band_filled) s.pixels_filled += f;
  if (stats) *stats = s;
  return {};
}

}  // namespace lidarq
