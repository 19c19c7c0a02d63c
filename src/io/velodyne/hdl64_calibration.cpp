// db.xml: <DB><distLSB_>0.2</distLSB_><points_><count>64</count><item><px><id_>0</id_>
// <rotCorrection_>-5.1</rotCorrection_><vertCorrection_>-7.2</vertCorrection_>
// <distCorrection_>111.0</distCorrection_><distCorrectionX_>118</distCorrectionX_>
// <distCorrectionY_>115</distCorrectionY_><vertOffsetCorrection_>21.5</vertOffsetCorrection_>
// <horizOffsetCorrection_>2.6</horizOffsetCorrection_><focalDistance_>1200</focalDistance_>
// <focalSlope_>1.25</focalSlope_></px></item>... </points_><minIntensity_><count>64</count>
// <item>5</item>...</minIntensity_><maxIntensity_>...</maxIntensity_></DB>. One item per laser;
// lengths in cm; other elements are ignored.

#include "io/velodyne/hdl64_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>

#include <fmt/format.h>

namespace lidarq::velodyne {

namespace {

// The number inside <tag>...</tag> within [from, to); nullopt when absent or not a number.
std::optional<double> number_in(const std::string& xml, std::size_t from, std::size_t to,
                                const std::string& tag) {
  const std::string open = "<" + tag + ">";
  const std::size_t at = xml.find(open, from);
  if (at == std::string::npos || at >= to) return std::nullopt;
  const char* start = xml.c_str() + at + open.size();
  char* end = nullptr;
  const double v = std::strtod(start, &end);
  if (end == start || !std::isfinite(v)) return std::nullopt;
  return v;
}

// The <item> numbers of a top-level array <tag><count>N</count><item>v</item>...</tag>; empty
// when the file has no such array.
std::vector<double> array_items(const std::string& xml, const std::string& tag) {
  std::vector<double> out;
  const std::size_t open = xml.find("<" + tag + ">");
  if (open == std::string::npos) return out;
  const std::size_t close = xml.find("</" + tag + ">", open);
  std::size_t at = open;
  while ((at = xml.find("<item>", at)) != std::string::npos && at < close) {
    const auto v = number_in(xml, at, close, "item");
    if (!v) break;
    out.push_back(*v);
    at += 6;
  }
  return out;
}

}  // namespace

Result<Hdl64Calibration> parse_hdl64_calibration(const std::string& xml) {
  const std::size_t points = xml.find("<points_>");
  if (points == std::string::npos)
    return fail(Errc::parse, "not an HDL-64E calibration (db.xml): no <points_>");
  Hdl64Calibration cal;
  if (auto lsb = number_in(xml, 0, points, "distLSB_")) {
    if (!(*lsb > 0 && *lsb < 10)) return fail(Errc::parse, "db.xml: distLSB_ is not in (0, 10) cm");
    cal.distance_unit_m = *lsb / 100.0;
  }
  std::vector<std::optional<LaserCalibration>> lasers(64);
  std::size_t at = points;
  int items = 0;
  while ((at = xml.find("<px>", at)) != std::string::npos) {
    const std::size_t end = xml.find("</px>", at);
    if (end == std::string::npos) return fail(Errc::parse, "db.xml: a <px> is not closed");
    const auto field = [&](const char* tag) { return number_in(xml, at, end, tag); };
    const auto id = field("id_");
    const auto vert = field("vertCorrection_");
    const auto rot = field("rotCorrection_");
    const auto dist = field("distCorrection_");
    if (!id || !vert || !rot || !dist)
      return fail(Errc::parse, fmt::format("db.xml: laser item {} lacks id_, vertCorrection_, "
                                           "rotCorrection_ or distCorrection_", items));
    if (*id < 0 || *id >= 64 || *id != std::floor(*id))
      return fail(Errc::parse, fmt::format("db.xml: laser id {} is not 0..63", *id));
    const auto dx = field("distCorrectionX_"), dy = field("distCorrectionY_");
    const double voff = field("vertOffsetCorrection_").value_or(0.0);
    const double hoff = field("horizOffsetCorrection_").value_or(0.0);
    const double focal = field("focalDistance_").value_or(0.0);
    const double slope = field("focalSlope_").value_or(0.0);
    const auto cm_ok = [](std::optional<double> v) { return !v || std::abs(*v) <= 1000; };
    if (std::abs(*vert) > 90 || std::abs(*rot) > 180 || !cm_ok(dist) || !cm_ok(dx) ||
        !cm_ok(dy) || std::abs(voff) > 100 || std::abs(hoff) > 100 || std::abs(focal) > 1e5 ||
        std::abs(slope) > 100)
      return fail(Errc::parse, fmt::format("db.xml: laser {} has corrections out of range", *id));
    LaserCalibration l;
    l.vert_deg = *vert;
    l.rot_deg = *rot;
    l.dist_m = *dist / 100.0;
    l.two_point = dx && dy;
    l.dist_x_m = dx.value_or(0.0) / 100.0;
    l.dist_y_m = dy.value_or(0.0) / 100.0;
    l.vert_offset_m = voff / 100.0;
    l.horiz_offset_m = hoff / 100.0;
    l.focal_distance = focal;
    l.focal_slope = slope;
    lasers[static_cast<std::size_t>(*id)] = l;
    ++items;
    at = end;
  }
  const std::vector<double> lo = array_items(xml, "minIntensity_");
  const std::vector<double> hi = array_items(xml, "maxIntensity_");
  for (std::size_t i = 0; i < lasers.size(); ++i) {
    if (!lasers[i]) return fail(Errc::parse, fmt::format("db.xml: no calibration for laser {}", i));
    LaserCalibration l = *lasers[i];
    if (i < lo.size()) l.min_intensity = lo[i];
    if (i < hi.size()) l.max_intensity = hi[i];
    if (!(l.min_intensity <= l.max_intensity))
      return fail(Errc::parse, fmt::format("db.xml: laser {}'s minIntensity_ exceeds its "
                                           "maxIntensity_", i));
    cal.lasers.push_back(l);
  }
  return cal;
}

Result<Hdl64Calibration> read_hdl64_calibration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(Errc::io, "cannot open the calibration (--calibration)").with_context(path);
  std::ostringstream s;
  s << in.rdbuf();
  auto parsed = parse_hdl64_calibration(s.str());
  if (!parsed) return parsed.error().with_context(path);
  return parsed;
}

// ros-drivers/velodyne, velodyne_pointcloud/src/lib/rawdata.cc, RawData::unpack() (the HDL-64E
// branch, after the HDL-64E S2/S3 manuals): the distance correction, the two-point near-range
// correction between (2.4 m, 1.93 m) and the far point 25.04 m, the vertical and horizontal
// offsets, and the focal intensity compensation; then to the ROS frame (x forward, y left).
CalibratedPoint calibrated_point(const LaserCalibration& l, double distance_unit_m,
                                 uint16_t raw_distance, uint8_t raw_intensity, double azimuth_deg) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const double distance = raw_distance * distance_unit_m + l.dist_m;
  const double cos_vert = std::cos(l.vert_deg * kDeg), sin_vert = std::sin(l.vert_deg * kDeg);
  const double rot = (azimuth_deg - l.rot_deg) * kDeg;
  const double cos_rot = std::cos(rot), sin_rot = std::sin(rot);
  const double h = l.horiz_offset_m, v = l.vert_offset_m;
  double corr_x = 0, corr_y = 0;
  if (l.two_point) {
    const double xy = distance * cos_vert - v * sin_vert;
    const double xx = std::abs(xy * sin_rot - h * cos_rot);
    const double yy = std::abs(xy * cos_rot + h * sin_rot);
    corr_x = (l.dist_m - l.dist_x_m) * (xx - 2.4) / (25.04 - 2.4) + l.dist_x_m - l.dist_m;
    corr_y = (l.dist_m - l.dist_y_m) * (yy - 1.93) / (25.04 - 1.93) + l.dist_y_m - l.dist_m;
  }
  const double dist_x = distance + corr_x, dist_y = distance + corr_y;
  const double x = (dist_x * cos_vert - v * sin_vert) * sin_rot - h * cos_rot;
  const double y = (dist_y * cos_vert - v * sin_vert) * cos_rot + h * sin_rot;
  const double z = dist_y * sin_vert + v * cos_vert;  // distance_y, as the manual does
  const double focal = 1.0 - l.focal_distance / 13100.0;
  const double near = 1.0 - raw_distance / 65535.0;
  double intensity = raw_intensity + l.focal_slope * std::abs(256.0 * focal * focal - 256.0 * near * near);
  intensity = std::clamp(intensity, l.min_intensity, l.max_intensity);
  return {y, -x, z, intensity};
}

}  // namespace lidarq::velodyne
