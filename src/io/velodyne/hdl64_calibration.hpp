#pragma once
// The HDL-64E S2/S3 calibration file (db.xml, as Velodyne ships it with each unit and VeloView
// reads it): per laser its angles, distance corrections, offsets and intensity terms, and the
// point a raw return of the laser stands for under them.

#include <cstdint>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::velodyne {

struct LaserCalibration {
  double vert_deg = 0;          // vertCorrection_: the laser's elevation
  double rot_deg = 0;           // rotCorrection_: subtracted from the block's azimuth
  double dist_m = 0;            // distCorrection_ (cm in the file): added to every range
  bool two_point = false;       // distCorrectionX_/Y_ given: the near-range correction applies
  double dist_x_m = 0;          // distCorrectionX_ (cm): the correction at the near point in x
  double dist_y_m = 0;          // distCorrectionY_ (cm): the correction at the near point in y
  double vert_offset_m = 0;     // vertOffsetCorrection_ (cm): the laser's height
  double horiz_offset_m = 0;    // horizOffsetCorrection_ (cm): its sideways offset
  double focal_distance = 0;    // focalDistance_, as the file gives it (the formula's unit)
  double focal_slope = 0;       // focalSlope_
  double min_intensity = 0;     // minIntensity_ (0 when the file has none)
  double max_intensity = 255;   // maxIntensity_ (255 when the file has none)
};

/// The 64 lasers of a db.xml, by laser id, and the distance unit (distLSB_, 0.2 cm when the
/// file does not say). Errors say what is missing; the caller adds the file name.
struct Hdl64Calibration {
  std::vector<LaserCalibration> lasers;
  double distance_unit_m = 0.002;
};
Result<Hdl64Calibration> parse_hdl64_calibration(const std::string& xml);

/// Reads and parses a db.xml file. Errors name it.
Result<Hdl64Calibration> read_hdl64_calibration(const std::string& path);

/// A calibrated return in the sensor frame (x forward, y left, z up, metres) and its corrected
/// intensity.
struct CalibratedPoint {
  double x = 0, y = 0, z = 0;
  double intensity = 0;
};

/// The point of a raw distance count and intensity byte of laser `l` fired at block azimuth
/// `azimuth_deg`: every term of the calibration, as velodyne_pointcloud's RawData::unpack()
/// applies them.
CalibratedPoint calibrated_point(const LaserCalibration& l, double distance_unit_m,
                                 uint16_t raw_distance, uint8_t raw_intensity, double azimuth_deg);

}  // namespace lidarq::velodyne
