#pragma once
// Real 128-beam frames for the suite: the OS-0-128, OS-1-128 and OS-2-128 captures in
// ouster_pcaps (5 frames of 128 x 1024), read through open_frame_source, as their native
// images and as the points those images hold.

#include <string>
#include <vector>

#include "lidarq/point_cloud.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq::bench {

/// One frame of a capture.
struct OusterFrame {
  std::string model;  // "os0-128", "os1-128", "os2-128": the sensor preset of its capture
  RangeImage image;   // the native image, with the capture's beam angles
};

/// Every frame of the three 128-beam captures under `data_dir`; empty when they are absent
/// or unreadable (the caller says so).
std::vector<OusterFrame> ouster128_frames(const std::string& data_dir);

/// The returns of a native image as points in the sensor frame, each pixel's range along its
/// row's elevation and its column's azimuth: what the sensor saw, as a cloud to project.
PointCloud points_of(const RangeImage& image);

}  // namespace lidarq::bench
