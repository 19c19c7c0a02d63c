#pragma once
// A sparse voxel hash grid over a point cloud, for radius neighbour counts without a k-d tree:
// points sorted by voxel key, one hash entry per occupied voxel. Memory is linear in the points
// whatever the extent of the cloud (no dense 3-D array).

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "lidarq/point_cloud.hpp"

namespace lidarq::sim {

class VoxelGrid {
 public:
  /// Indexes the points of `cloud` for which `usable[i]` is set, in voxels of edge `voxel_m`.
  VoxelGrid(const PointCloud& cloud, const std::vector<uint8_t>& usable, double voxel_m);

  /// How many other indexed points lie within `radius_m` of point i, counting no further than
  /// `enough` (the filters only need to know whether there are at least k).
  int count_neighbors(std::size_t i, double radius_m, int enough) const;

 private:
  uint64_t key(int64_t ix, int64_t iy, int64_t iz) const;
  int64_t cell(float coordinate) const;

  const PointCloud& cloud_;
  double voxel_;
  std::vector<uint32_t> order_;                               // point indices sorted by key
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> voxels_;  // key -> [begin, end)
};

}  // namespace lidarq::sim
