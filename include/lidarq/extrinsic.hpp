#pragma once
// The sensor's pose in the frame a file stores its points in (--extrinsic): datasets often keep
// points in a vehicle or base frame, and the range image must be made from the sensor's own
// origin, or every ring's elevation changes with range.

#include <array>
#include <optional>
#include <string>
#include <string_view>

#include "lidarq/point_cloud.hpp"

namespace lidarq {

/// A rigid transform, row-major 4x4: a point p in the sensor frame is `matrix * p` in the
/// data's frame. Points are moved into the sensor frame with its inverse.
struct Extrinsic {
  std::array<double, 16> matrix{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  bool operator==(const Extrinsic&) const = default;
};

/// Parses "x y z roll pitch yaw" (metres, degrees; R = Rz(yaw) Ry(pitch) Rx(roll), as ROS) or
/// the 16 numbers of a row-major 4x4 matrix, separated by spaces or commas. Nullopt for any
/// other count, a non-number, or a matrix that is not a rotation and translation (last row
/// 0 0 0 1, rotation orthonormal with determinant 1, to 1e-4).
std::optional<Extrinsic> parse_extrinsic(std::string_view text);

/// The 16 numbers, space-separated in round-trip precision: parse_extrinsic reads them back.
std::string to_text(const Extrinsic& extrinsic);

/// The cloud's points moved from the data's frame into the sensor's (the inverse transform);
/// the other channels as they were.
PointCloud to_sensor_frame(const PointCloud& cloud, const Extrinsic& extrinsic);
/// to_sensor_frame in place: for a stream of frames, whose clouds are moved without a new one.
void move_to_sensor_frame(PointCloud& cloud, const Extrinsic& extrinsic);

}  // namespace lidarq
