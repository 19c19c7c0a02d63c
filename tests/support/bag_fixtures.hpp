#pragma once
// The recordings the bag tests read, made from three small real frames of ../shared/data:
// the frames, their PointCloud2 records (with a std_msgs/String topic between), MCAP files and
// python3-rosbag ROS 1 bags of them. Shared by the reader tests (test_bags) and the command
// tests (test_cli_bags).

#include <cstdint>
#include <string>
#include <vector>

#include "io/ros/pointcloud2.hpp"
#include "lidarq/point_cloud.hpp"
#include "support/ros_writers.hpp"

namespace lidarq::test {

struct Frames {
  std::vector<std::string> bins;
  std::vector<PointCloud> clouds;
};

/// Three small real frames of three sensors (the tests stay fast; decode/bag-* reads 64-beam
/// clouds): a KITTI crop (x y z intensity), a nuScenes frame (with rings: a uint16 `ring`
/// field in the bags) and a RADIATE frame (CSV).
const Frames& test_frames();

/// Header stamp of frame i in nanoseconds: 0.1 s apart, from an epoch time whose last digits a
/// double would lose.
inline constexpr int64_t kStamp0 = 1317000000LL * 1000000000LL + 123456789;
inline int64_t stamp_of(int i) { return kStamp0 + i * 100000000LL; }

/// The frames as PointCloud2 messages on /points, with a std_msgs/String on /chatter between.
std::vector<BagRecord> records_of(const Frames& f, ros::MessageEncoding e, std::size_t n = 3);

/// The frames as records_of gives them, each message with a float32 field `field` after the
/// others holding the frame's own intensities, and `intensity` holding others (half of each
/// plus one): read by `field`, a frame is its file; read by the default names, it is not.
std::vector<BagRecord> records_with_field(const Frames& f, ros::MessageEncoding e,
                                          const std::string& field);

/// An MCAP fixture `name` of the records (one channel per topic).
std::string write_mcap(const std::string& name, const std::vector<BagRecord>& records,
                       McapWriter::Options options);

/// Two frames on /points, and the first again on /points_front: two PointCloud2 topics.
std::string two_cloud_topics_mcap(const std::string& name);

/// A ROS 1 bag fixture `name` of `records` in `compression` ("none", "bz2", "lz4"), written by
/// python3-rosbag once per build (kept in LIDARQ_TEST_CACHE_DIR) and copied from there; ""
/// when it could not be written.
std::string cached_ros1_bag(const std::string& name, const std::vector<BagRecord>& records,
                            const std::string& compression);

/// run_<compression>.bag of the three frames, written once per process (ctest runs each test
/// in its own: a test writes only the bag it reads); "" when it could not be written.
std::string ros1_fixture(const std::string& compression);

/// A rosbag2 folder `name` split into two storage files ("sqlite3": run_0.db3, run_1.db3;
/// "mcap": run_0.mcap, run_1.mcap), the first with the records before `split`, the second the
/// rest, and a metadata.yaml listing both; "" when it could not be written.
std::string split_rosbag2(const std::string& name, const std::string& storage,
                          const std::vector<BagRecord>& records, std::size_t split);

}  // namespace lidarq::test
