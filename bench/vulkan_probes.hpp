#pragma once
// Vulkan costs outside the steady-state frame: the fixed cost of a submission (an empty
// kernel), pipeline creation, and the first frame of a fresh scorer against the frames after it.

#include "lidarq/devices.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq::bench {

/// Registers vulkan/<i>/empty_submission, vulkan/<i>/cold_start/<what> for device `device`,
/// the cold start scoring `frame` with `config` (labelled `what`).
void register_vulkan_probes(const DeviceInfo& device, const RangeImage& frame,
                            const MetricConfig& config, const std::string& what);

}  // namespace lidarq::bench
