// --extrinsic: parsing a pose, and moving points into the sensor's frame before projection.

#include "lidarq/extrinsic.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace lidarq {

namespace {

constexpr double kRigidTolerance = 1e-4;

std::optional<std::vector<double>> numbers_of(std::string_view text) {
  std::vector<double> out;
  std::string token;
  auto flush = [&]() -> bool {
    if (token.empty()) return true;
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size() || !std::isfinite(v)) return false;
    out.push_back(v);
    token.clear();
    return true;
  };
  for (char c : text) {
    if (c == ' ' || c == ',' || c == '\t' || c == '\n') {
      if (!flush()) return std::nullopt;
    } else {
      token.push_back(c);
    }
  }
  if (!flush()) return std::nullopt;
  return out;
}

Extrinsic from_pose(const std::vector<double>& p) {
  const double k = std::numbers::pi / 180.0;
  const double cr = std::cos(p[3] * k), sr = std::sin(p[3] * k);
  const double cp = std::cos(p[4] * k), sp = std::sin(p[4] * k);
  const double cy = std::cos(p[5] * k), sy = std::sin(p[5] * k);
  Extrinsic e;
  e.matrix = {cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, p[0],
              sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, p[1],
              -sp,     cp * sr,                cp * cr,                p[2],
              0,       0,                      0,                      1};
  return e;
}

bool is_rigid(const std::array<double, 16>& m) {
  if (std::abs(m[12]) > kRigidTolerance || std::abs(m[13]) > kRigidTolerance ||
      std::abs(m[14]) > kRigidTolerance || std::abs(m[15] - 1) > kRigidTolerance)
    return false;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double dot = 0;
      for (int c = 0; c < 3; ++c) dot += m[a * 4 + c] * m[b * 4 + c];
      if (std::abs(dot - (a == b ? 1.0 : 0.0)) > kRigidTolerance) return false;
    }
  const double det = m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
                     m[2] * (m[4] * m[9] - m[5] * m[8]);
  return det > 0;
}

}  // namespace

std::optional<Extrinsic> parse_extrinsic(std::string_view text) {
  auto v = numbers_of(text);
  if (!v) return std::nullopt;
  if (v->size() == 6) return from_pose(*v);
  if (v->size() != 16) return std::nullopt;
  Extrinsic e;
  for (std::size_t i = 0; i < 16; ++i) e.matrix[i] = (*v)[i];
  if (!is_rigid(e.matrix)) return std::nullopt;
  return e;
}

std::string to_text(const Extrinsic& extrinsic) { return fmt::format("{}", fmt::join(extrinsic.matrix, " ")); }

PointCloud to_sensor_frame(const PointCloud& cloud, const Extrinsic& extrinsic) {
  PointCloud out = cloud;
  move_to_sensor_frame(out, extrinsic);
  return out;
}

void move_to_sensor_frame(PointCloud& cloud, const Extrinsic& extrinsic) {
  // p_sensor = R^T (p_data - t): the inverse of a rotation is its transpose.
  const auto& m = extrinsic.matrix;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double dx = cloud.x[i] - m[3], dy = cloud.y[i] - m[7], dz = cloud.z[i] - m[11];
    cloud.x[i] = static_cast<float>(m[0] * dx + m[4] * dy + m[8] * dz);
    cloud.y[i] = static_cast<float>(m[1] * dx + m[5] * dy + m[9] * dz);
    cloud.z[i] = static_cast<float>(m[2] * dx + m[6] * dy + m[10] * dz);
  }
}

}  // namespace lidarq
