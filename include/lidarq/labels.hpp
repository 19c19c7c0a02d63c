#pragma once
// Per-point class labels in SemanticKITTI's .label format: one little-endian uint32 per point,
// the class in the low 16 bits and an instance id in the high 16.

#include <cstdint>
#include <string>
#include <vector>

#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// The class of every point (label & 0xFFFF), in file order.
Result<std::vector<uint32_t>> read_labels(const std::string& path);

/// Reads `label_path` into cloud.label; the file must have exactly one label per point.
Status attach_labels(PointCloud& cloud, const std::string& label_path);

}  // namespace lidarq
