#pragma once
// Checks every backend makes on its input before scoring.

#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq {

/// The configuration is valid for the image, and the image's buffers match its geometry.
Status check_image(const RangeImage& image, const MetricConfig& config);

}  // namespace lidarq
