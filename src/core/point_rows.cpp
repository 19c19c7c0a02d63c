// Points in caller-owned rows, projected in place by the same loop as a PointCloud
// (project_points): only the element access differs, so the images are the same bit for bit.

#include "lidarq/point_rows.hpp"

#include <fmt/format.h>

#include "core/project_points.hpp"
#include "io/file_bytes.hpp"

namespace lidarq {

namespace {

// One field of every row, indexable like a PointCloud's vector.
struct Column {
  const float* first = nullptr;
  std::size_t stride = 0;
  std::size_t count = 0;
  float operator[](std::size_t i) const { return first[i * stride]; }
  std::size_t size() const { return count; }
};

// The rows seen as the PointCloud that project_points expects.
struct RowsCloud {
  Column x, y, z, intensity, ring;
  std::size_t size() const { return x.count; }
};

RowsCloud columns(const PointRows& p) {
  auto column = [&](std::size_t field) { return Column{p.data + field, p.stride, p.count}; };
  return {column(0), column(1), column(2), column(3),
          p.has_ring() ? column(4) : Column{nullptr, p.stride, 0}};
}

Result<RangeImage> project_rows(const RowsCloud& cloud, const FrameSetup& setup,
                                ProjectionStats* stats) {
  const ImageGeometry& geometry = setup.geometry;
  LIDARQ_TRY(validate(geometry));
  if (!setup.rings)
    return detail::project_points(
        cloud, geometry,
        [&](std::size_t, double el) { return detail::row_of_elevation(el, geometry); }, stats);
  LIDARQ_TRY(validate(*setup.rings, geometry));
  if (cloud.ring.size() != cloud.size())
    return fail(Errc::invalid_argument,
                "rows from rings need a ring per point: give (N, 5) points, the 5th the ring");
  // Checked up front, as a .bin reader checks them while reading: a bad ring fails the frame.
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (auto ring = io::ring_from_number(cloud.ring[i]); !ring)
      return ring.error().with_context(fmt::format("point {}", i));
  const auto& table = setup.rings->ring_to_row;
  return detail::project_points(
      cloud, geometry,
      [&](std::size_t i, double) {
        const auto ring = static_cast<std::size_t>(cloud.ring[i]);  // checked above
        if (ring >= table.size()) return detail::kInvalid;
        return table[ring] < 0 ? detail::kOutOfFov : table[ring];
      },
      stats);
}

}  // namespace

Result<SetupFrame> frame_image(const PointRows& points, const FrameSetup& setup) {
  if (points.stride < 4)
    return fail(Errc::invalid_argument,
                fmt::format("points have {} fields; x, y, z and intensity are needed", points.stride));
  if (setup.labels)
    return fail(Errc::invalid_argument, "labels: points given as an array have no .label file");
  SetupFrame out;
  auto projected = project_rows(columns(points), setup, &out.stats);
  if (!projected) return projected.error();
  out.image = std::move(projected).value();
  LIDARQ_TRY(validate(setup.metric, out.image.geometry));
  return out;
}

}  // namespace lidarq
