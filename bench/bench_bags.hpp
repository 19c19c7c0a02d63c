#pragma once
// The ROS recordings the benchmark reads: ten 64-beam clouds (KITTI HDL-64 frame 000000) as a
// PointCloud2 topic, written on first use to a temp folder removed at exit by the tests'
// spec-following writers (bench/bag_decode.cpp).

#include <string>

namespace lidarq::bench {

/// Messages in each recording.
inline constexpr int kBagMessages = 10;

/// The recording of `format` ("ros1-none", "ros1-lz4", "ros1-bz2", "mcap-none", "mcap-lz4",
/// "mcap-zstd", "rosbag2-sqlite"); empty when it cannot be written (no data folder, or no
/// python3-rosbag for the ROS 1 ones).
std::string bench_bag(const std::string& format);

}  // namespace lidarq::bench
