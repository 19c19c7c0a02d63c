#pragma once
// Sensor presets: the image geometry, default cell and intensity scale of known LiDARs, so a
// user names the sensor (--sensor hdl64) instead of typing its angles; and elevation tables
// from a file (--elevations FILE) for sensors not listed.

#include <string>
#include <vector>

#include "lidarq/geometry.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// What lidarq knows about one sensor model.
struct SensorPreset {
  std::string name;         // as --sensor spells it
  std::string description;  // one line: the model and where its angles come from
  /// Rows = beams, the field of view, and for beams not evenly spaced the angle of every beam
  /// (row 0 the highest). Uniform sensors leave the table empty: their beams sit on the row
  /// centres of a field of view extended half a beam spacing past the outer beams.
  ImageGeometry geometry;
  /// The preset's cell (every preset sets it): divides geometry.rows, and cols when it
  /// divides every column count the preset allows. The setup's default cell is hdl64's.
  int cell_rows = 0;
  int cell_cols = 0;
  /// The top of the sensor's intensity scale (1 for KITTI reflectance, 255 for 8-bit), for
  /// choosing a reference intensity.
  double intensity_max = 255.0;
  /// How a point's `ring` maps to a row, under the convention of the sensor's usual driver
  /// (see each preset). Empty when rows cannot come from rings for this sensor.
  RingMapping rings;
  /// The column counts the sensor itself scans at (Ouster: 512, 1024, 2048); empty when any
  /// count is a choice of the image only.
  std::vector<int> allowed_cols;
};

/// Every preset's name, in a stable order (for --help and --list-sensors).
std::vector<std::string> sensor_names();

/// The preset called `name`; `cols` 0 keeps its default column count, another value replaces
/// it (it must be one of allowed_cols where the preset has them).
Result<SensorPreset> sensor_preset(const std::string& name, int cols = 0);

/// The preset of a sensor as a capture identifies it (vendor "velodyne" model "HDL-32E":
/// "hdl32"; "ouster" "OS-1-128": "os1-128"), or "" when lidarq has no preset of that model.
std::string preset_for_model(const std::string& vendor, const std::string& model);

/// Reads beam elevations in degrees, one per line ('#' starts a comment, blank lines skipped),
/// in any order, and returns them sorted highest first: the table for ImageGeometry's
/// row_elevation_deg. Two equal angles are an error (two rows would have one angle).
Result<std::vector<double>> read_elevation_table(const std::string& path);

}  // namespace lidarq
