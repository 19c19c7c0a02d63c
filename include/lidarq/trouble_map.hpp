#pragma once
// Where the trouble is in a frame: the share of low cells by azimuth sector and by elevation
// band, and the share of pixels without a return by sector (a blocked or dirty window shows as
// a sector with no returns). docs/METRIC.md section 10 defines a low cell and the sectors.

#include <array>
#include <string>

#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq {

/// A cell is low when it is occupied and the term the score averages for it (combine(I, K)) is
/// below this: little spatial autocorrelation of ranges, as scatter from rain, fog or snow
/// gives. Clean frames' cells mostly sit well above it.
inline constexpr double kLowCellTerm = 0.2;
inline constexpr int kSectors = 8;
/// Elevation bands by a cell's centre elevation (degrees): ground below -2, horizon -2..+2,
/// sky above +2. When cells are taller than the horizon band and no centre falls within it,
/// the cell rows whose rows reach into -2..+2 are the horizon band.
inline constexpr double kHorizonBelowDeg = -2.0;
inline constexpr double kHorizonAboveDeg = 2.0;
enum class Band { ground, horizon, sky };
const char* to_string(Band band);

/// Shares in [0, 1]; NaN where a sector or band has no occupied cell (no pixel, for no_return).
/// Sector s (1..8 as printed, index s-1) is centred on azimuth (s-1) x 45 degrees: 1 ahead
/// (x), 3 left (+y), 5 behind, 7 right.
struct TroubleMap {
  std::array<double, kSectors> low_by_sector{};
  std::array<double, 3> low_by_band{};  // Band order
  std::array<double, kSectors> no_return_by_sector{};
  int low_cells = 0;
  int occupied_cells = 0;
};

/// The map of a scored frame and the image it scored (the same grid).
TroubleMap trouble_map(const FrameScore& frame, const RangeImage& image, const MetricConfig& config);
/// The share of pixels without a return per sector: the part of the map that needs the image,
/// for callers that hand the image on before the score comes back (the Monitor).
std::array<double, kSectors> no_return_by_sector(const RangeImage& image);
/// The map from the score, the image's geometry and its no_return_by_sector.
TroubleMap trouble_map(const FrameScore& frame, const ImageGeometry& geometry,
                       const MetricConfig& config, const std::array<double, kSectors>& no_return);

/// One phrase for a state change: "rain-like scatter in sectors 2-4, ground band", "no returns
/// in sector 5 (blocked window?)", both joined by "; ", or "" when no sector or band stands out.
std::string trouble_phrase(const TroubleMap& map);
/// trouble_phrase into `out` (its old text replaced, its capacity kept): the Monitor's reports
/// reuse their string, so a steady stream of frames whose phrase fits allocates nothing.
void trouble_phrase_into(const TroubleMap& map, std::string& out);

}  // namespace lidarq
