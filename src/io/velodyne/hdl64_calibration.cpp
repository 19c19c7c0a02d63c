// db.xml: <DB><points_><count>64</count><item><px><id_>0</id_><rotCorrection_>-5.1</rotCorrection_>
// <vertCorrection_>-7.2</vertCorrection_><distCorrection_>111.0</distCorrection_>...</px></item>
// ... One item per laser; other elements are ignored.

#include "io/velodyne/hdl64_calibration.hpp"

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

}  // namespace

Result<std::vector<LaserCalibration>> parse_hdl64_calibration(const std::string& xml) {
  const std::size_t points = xml.find("<points_>");
  if (points == std::string::npos)
    return fail(Errc::parse, "not an HDL-64E calibration (db.xml): no <points_>");
  std::vector<std::optional<LaserCalibration>> lasers(64);
  std::size_t at = points;
  int items = 0;
  while ((at = xml.find("<px>", at)) != std::string::npos) {
    const std::size_t end = xml.find("</px>", at);
    if (end == std::string::npos) return fail(Errc::parse, "db.xml: a <px> is not closed");
    const auto id = number_in(xml, at, end, "id_");
    const auto vert = number_in(xml, at, end, "vertCorrection_");
    const auto rot = number_in(xml, at, end, "rotCorrection_");
    const auto dist = number_in(xml, at, end, "distCorrection_");
    if (!id || !vert || !rot || !dist)
      return fail(Errc::parse, fmt::format("db.xml: laser item {} lacks id_, vertCorrection_, "
                                           "rotCorrection_ or distCorrection_", items));
    if (*id < 0 || *id >= 64 || *id != std::floor(*id))
      return fail(Errc::parse, fmt::format("db.xml: laser id {} is not 0..63", *id));
    if (std::abs(*vert) > 90 || std::abs(*rot) > 180 || std::abs(*dist) > 1000)
      return fail(Errc::parse, fmt::format("db.xml: laser {} has corrections out of range", *id));
    lasers[static_cast<std::size_t>(*id)] = LaserCalibration{*vert, *rot, *dist / 100.0};
    ++items;
    at = end;
  }
  std::vector<LaserCalibration> out;
  for (std::size_t i = 0; i < lasers.size(); ++i) {
    if (!lasers[i]) return fail(Errc::parse, fmt::format("db.xml: no calibration for laser {}", i));
    out.push_back(*lasers[i]);
  }
  return out;
}

Result<std::vector<LaserCalibration>> read_hdl64_calibration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(Errc::io, "cannot open the calibration (--calibration)").with_context(path);
  std::ostringstream s;
  s << in.rdbuf();
  auto parsed = parse_hdl64_calibration(s.str());
  if (!parsed) return parsed.error().with_context(path);
  return parsed;
}

}  // namespace lidarq::velodyne
