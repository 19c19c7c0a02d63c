#pragma once
// Point clouds that test a projection: the real frames of the data folder, and points placed
// on pixel, field-of-view and beam-table edges. Shared by the host fast path's tests
// (test_fast_projection.cpp) and the device projection's (test_device_projection.cpp).

#include <string>
#include <vector>

#include "lidarq/geometry.hpp"
#include "lidarq/point_cloud.hpp"

namespace lidarq::test {

/// The KITTI, nuScenes, WADS and RADIATE frames of the data folder (sorted; empty without it).
std::vector<std::string> real_frames();

/// Points whose exact angle is a column or row edge (or a beam table's midpoint, or a field
/// of view's edge), and their float neighbours on either side, and points 1e-4 to 1e-3
/// degrees from the edges (across the fast paths' margins); intensity = the point index.
PointCloud points_on_edges(const ImageGeometry& g);

}  // namespace lidarq::test
