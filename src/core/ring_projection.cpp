// Rows from the ring field. A ring past the table's end is not a beam of the sensor the
// mapping describes (a corrupt value, or the wrong preset), so such points count as invalid;
// a ring mapped to -1 is a real beam the image leaves out, like a point outside the field of
// view.

#include <fmt/format.h>

#include "core/project_points.hpp"
#include "lidarq/projection.hpp"

namespace lidarq {

RingMapping RingMapping::bottom_up(int rows) {
  RingMapping m;
  for (int ring = 0; ring < rows; ++ring) m.ring_to_row.push_back(rows - 1 - ring);
  return m;
}

RingMapping RingMapping::top_down(int rows) {
  RingMapping m;
  for (int ring = 0; ring < rows; ++ring) m.ring_to_row.push_back(ring);
  return m;
}

Status validate(const RingMapping& mapping, const ImageGeometry& geometry) {
  if (mapping.ring_to_row.empty()) return fail(Errc::invalid_argument, "ring mapping is empty");
  // ring is a uint16_t: a longer table could never be indexed past 65535.
  if (mapping.ring_to_row.size() > 65536)
    return fail(Errc::invalid_argument,
                fmt::format("ring mapping has {} entries; rings only go to 65535",
                            mapping.ring_to_row.size()));
  for (std::size_t ring = 0; ring < mapping.ring_to_row.size(); ++ring) {
    const int row = mapping.ring_to_row[ring];
    if (row < -1 || row >= geometry.rows)
      return fail(Errc::invalid_argument,
                  fmt::format("ring mapping sends ring {} to row {}, outside the image's {} rows",
                              ring, row, geometry.rows));
  }
  return {};
}

Result<RangeImage> project(const PointCloud& cloud, const ImageGeometry& geometry,
                           const RingMapping& rings, ProjectionStats* stats) {
  return detail::project_shared(cloud, geometry, &rings, stats);
}

}  // namespace lidarq
