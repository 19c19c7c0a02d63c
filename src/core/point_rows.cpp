// Points in caller-owned rows, projected in place by the same loop as a PointCloud
// (project_points): only the element access differs, so the images are the same bit for bit.

#include "lidarq/point_rows.hpp"

#include <fmt/format.h>

#include "core/project_points.hpp"
#include "core/rows_cloud.hpp"
#include "lidarq/input_checks.hpp"
#include "io/file_bytes.hpp"

namespace lidarq {

namespace {

using detail::columns;
using detail::RowsCloud;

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
  const auto& table = setup.rings->ring_to_row;
  return detail::project_points(
      cloud, geometry,
      [&](std::size_t i, double) {
        const auto ring = static_cast<std::size_t>(cloud.ring[i]);  // checked by frame_image
        if (ring >= table.size()) return detail::kInvalid;
        return table[ring] < 0 ? detail::kOutOfFov : table[ring];
      },
      stats);
}

// The rows as a PointCloud of their own (a copy), for what moves the points.
PointCloud cloud_of(const PointRows& p) {
  const RowsCloud c = columns(p);
  PointCloud out;
  out.x.resize(p.count);
  out.y.resize(p.count);
  out.z.resize(p.count);
  out.intensity.resize(p.count);
  if (c.has_ring()) out.ring.resize(p.count);
  for (std::size_t i = 0; i < p.count; ++i) {
    out.x[i] = c.x[i];
    out.y[i] = c.y[i];
    out.z[i] = c.z[i];
    out.intensity[i] = c.intensity[i];
    if (c.has_ring()) out.ring[i] = static_cast<uint16_t>(c.ring[i]);  // checked before
  }
  return out;
}

}  // namespace

Result<SetupFrame> frame_image(const PointRows& points, const FrameSetup& setup) {
  if (points.stride < 4)
    return fail(Errc::invalid_argument,
                fmt::format("points have {} fields; x, y, z and intensity are needed", points.stride));
  if (setup.labels)
    return fail(Errc::invalid_argument, "labels: points given as an array have no .label file");
  const RowsCloud cloud = columns(points);
  // Checked up front, as a .bin reader checks them while reading: a bad ring fails the frame.
  for (std::size_t i = 0; i < cloud.ring.size(); ++i)
    if (auto ring = io::ring_from_number(cloud.ring[i]); !ring)
      return ring.error().with_context(fmt::format("point {}", i));
  // Points in another frame than the sensor's are moved, which needs a copy of them.
  if (setup.extrinsic) return frame_image(cloud_of(points), setup);
  LIDARQ_TRY(check_intensity(points, setup));
  SetupFrame out;
  auto projected = project_rows(cloud, setup, &out.stats);
  if (!projected) return projected.error();
  out.image = std::move(projected).value();
  LIDARQ_TRY(validate(setup.metric, out.image.geometry));
  out.warnings = check_cloud(points, setup, out.stats);
  return out;
}

}  // namespace lidarq
