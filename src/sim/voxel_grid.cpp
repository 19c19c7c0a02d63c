#include "sim/voxel_grid.hpp"

#include <algorithm>
#include <cmath>

namespace lidarq::sim {
namespace {

// 21 bits per axis; indices beyond are clamped, which only merges far voxels (every candidate
// is still checked by its exact distance, so the counts stay right).
constexpr int64_t kHalf = int64_t{1} << 20;

}  // namespace

VoxelGrid::VoxelGrid(const PointCloud& cloud, const std::vector<uint8_t>& usable, double voxel_m)
    : cloud_(cloud), voxel_(voxel_m) {
  std::vector<std::pair<uint64_t, uint32_t>> keyed;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (usable[i])
      keyed.emplace_back(key(cell(cloud.x[i]), cell(cloud.y[i]), cell(cloud.z[i])),
                         static_cast<uint32_t>(i));
  std::sort(keyed.begin(), keyed.end());
  order_.resize(keyed.size());
  voxels_.reserve(keyed.size() / 4 + 1);
  for (std::size_t j = 0; j < keyed.size(); ++j) {
    order_[j] = keyed[j].second;
    if (j == 0 || keyed[j].first != keyed[j - 1].first)
      voxels_[keyed[j].first] = {static_cast<uint32_t>(j), static_cast<uint32_t>(j)};
    voxels_[keyed[j].first].second = static_cast<uint32_t>(j + 1);
  }
}

int64_t VoxelGrid::cell(float coordinate) const {
  const double c = std::floor(coordinate / voxel_);
  return static_cast<int64_t>(std::clamp(c, double(-kHalf), double(kHalf - 1)));
}

uint64_t VoxelGrid::key(int64_t ix, int64_t iy, int64_t iz) const {
  auto field = [](int64_t i) { return static_cast<uint64_t>(std::clamp(i, -kHalf, kHalf - 1) + kHalf); };
  return field(ix) << 42 | field(iy) << 21 | field(iz);
}

int VoxelGrid::count_neighbors(std::size_t i, double radius_m, int enough) const {
  const float px = cloud_.x[i], py = cloud_.y[i], pz = cloud_.z[i];
  const int64_t cx = cell(px), cy = cell(py), cz = cell(pz);
  const int64_t reach = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(radius_m / voxel_)));
  const double r2 = radius_m * radius_m;
  int found = 0;
  for (int64_t dx = -reach; dx <= reach; ++dx) {
    for (int64_t dy = -reach; dy <= reach; ++dy) {
      for (int64_t dz = -reach; dz <= reach; ++dz) {
        const auto it = voxels_.find(key(cx + dx, cy + dy, cz + dz));
        if (it == voxels_.end()) continue;
        for (uint32_t j = it->second.first; j < it->second.second; ++j) {
          const uint32_t q = order_[j];
          if (q == i) continue;
          const double ex = cloud_.x[q] - px, ey = cloud_.y[q] - py, ez = cloud_.z[q] - pz;
          if (ex * ex + ey * ey + ez * ez <= r2 && ++found >= enough) return found;
        }
      }
    }
  }
  return found;
}

}  // namespace lidarq::sim
