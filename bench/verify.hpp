#pragma once
// Checks a path's output before it is timed: against the reference scorer on the whole frame
// where that is affordable, else on a sample of cells cropped out as one-cell images, and
// against another path on every cell.

#include <string>

#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq::bench {

constexpr double kMoranTolerance = 1e-4;

/// Empty when every cell agrees (n exact, NaN-ness, |dI| <= kMoranTolerance), else the first
/// disagreement in words.
std::string compare_frames(const FrameScore& got, const FrameScore& want);

/// Empty when `samples` cells spread over the grid agree with the reference scorer run on
/// each cell alone (a one-cell image at the cell's own angles).
std::string compare_sampled_cells(const RangeImage& image, const MetricConfig& config,
                                  const FrameScore& got, int samples);

}  // namespace lidarq::bench
