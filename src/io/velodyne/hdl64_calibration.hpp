#pragma once
// The HDL-64E S2/S3 calibration file (db.xml, as Velodyne ships it with each unit and VeloView
// reads it): per laser its vertical and rotational correction and distance offset.

#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::velodyne {

struct LaserCalibration {
  double vert_deg = 0;   // vertCorrection_: the laser's elevation
  double rot_deg = 0;    // rotCorrection_: its azimuth offset
  double dist_m = 0;     // distCorrection_ (cm in the file): added to every range
};

/// The 64 lasers of a db.xml, by laser id. Errors say what is missing; the caller adds the
/// file name.
Result<std::vector<LaserCalibration>> parse_hdl64_calibration(const std::string& xml);

/// Reads and parses a db.xml file. Errors name it.
Result<std::vector<LaserCalibration>> read_hdl64_calibration(const std::string& path);

}  // namespace lidarq::velodyne
