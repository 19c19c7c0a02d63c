#include "core/image_checks.hpp"

#include <fmt/format.h>

namespace lidarq {

Status check_image(const RangeImage& image, const MetricConfig& config) {
  LIDARQ_TRY(validate(config, image.geometry));
  const auto pixels = static_cast<std::size_t>(image.geometry.pixels());
  if (image.range.size() != pixels || image.intensity.size() != pixels)
    return fail(Errc::invalid_argument,
                fmt::format("range image buffers hold {} ranges and {} intensities for a {}x{} "
                            "geometry",
                            image.range.size(), image.intensity.size(), image.geometry.rows,
                            image.geometry.cols));
  return {};
}

}  // namespace lidarq
