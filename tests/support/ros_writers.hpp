#pragma once
// Writers of ROS recordings for the tests, each following its specification rather than the
// reader: sensor_msgs/PointCloud2 in ROS 1 serialization and CDR, MCAP files (chunked with
// zstd, lz4 or none, or unchunked; with or without a summary), rosbag2 SQLite databases, and
// ROS 1 bags through Debian's python3-rosbag.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq::test {

/// A PointCloud2 message, field by field.
struct Cloud2 {
  struct Field {
    std::string name;
    uint32_t offset = 0;
    uint8_t datatype = 7;  // FLOAT32
    uint32_t count = 1;
  };
  int32_t sec = 0;
  uint32_t nsec = 0;
  std::string frame_id = "velodyne";
  uint32_t height = 1;
  uint32_t width = 0;
  std::vector<Field> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0;
  uint32_t row_step = 0;
  std::string data;
  bool is_dense = true;
};

/// The cloud as float32 x y z intensity (point_step 16), plus a uint16 ring at 16 (point_step
/// 18) when it has rings; unorganized (height 1).
Cloud2 cloud2_of(const PointCloud& cloud, int32_t sec, uint32_t nsec);

/// ROS 1 serialization: packed little-endian, uint32-length strings and arrays.
std::string serialize_ros1(const Cloud2& m);
/// ROS 2 CDR (little-endian, CDR_LE encapsulation header 00 01 00 00, natural alignment).
std::string serialize_cdr(const Cloud2& m);

/// An MCAP file written record by record (https://mcap.dev/spec).
class McapWriter {
 public:
  struct Options {
    bool chunked = true;
    std::string compression = "zstd";  // "", "zstd" or "lz4"
    bool summary = true;
    int messages_per_chunk = 2;
  };
  explicit McapWriter(Options options);

  /// A schema (encoding ros2msg) and a channel on it; returns the channel id.
  uint16_t add_channel(const std::string& topic, const std::string& schema_name,
                       const std::string& message_encoding = "cdr");
  void add_message(uint16_t channel, uint64_t log_time, std::string_view data);
  /// The whole file.
  std::string finish();

  /// Record builders (opcode, uint64 length, content), public for the byte-layout tests.
  static std::string header_record(const std::string& profile, const std::string& library);
  static std::string message_record(uint16_t channel, uint32_t sequence, uint64_t log_time,
                                    uint64_t publish_time, std::string_view data);

 private:
  void flush_chunk();

  Options options_;
  std::string file_;
  std::vector<std::string> schema_records_, channel_records_;
  struct Pending {
    uint16_t channel;
    uint64_t log_time;
    std::string record;
  };
  std::vector<Pending> pending_;
  std::vector<std::string> chunk_indexes_;
  std::vector<std::pair<uint16_t, uint64_t>> counts_;
  uint64_t message_count_ = 0, start_ = UINT64_MAX, end_ = 0;
  uint32_t chunk_count_ = 0, sequence_ = 0;
};

/// A message of a test recording.
struct BagRecord {
  std::string topic;
  std::string type;  // "sensor_msgs/msg/PointCloud2", "std_msgs/msg/String", ...
  int64_t time_ns = 0;
  std::string data;  // serialized
};

/// A rosbag2 SQLite database (schema of rosbag2's sqlite3 storage plugin) at `path`, and a
/// metadata.yaml beside it naming it.
Status write_rosbag2_sqlite(const std::string& path, const std::vector<BagRecord>& records);

/// A small ROS 1 bag as a recorder leaves it when killed: bag header with index_pos 0, one
/// uncompressed chunk of connection and message records, no index (fuzz seeds, tests).
std::string unindexed_ros1_bag(const std::vector<BagRecord>& records);

/// ROS 1 bags written by python3-rosbag, one per (path, chunk compression "none", "bz2" or
/// "lz4"), each holding all the records; their data in ROS 1 serialization, types
/// "sensor_msgs/PointCloud2" or "std_msgs/String".
Status write_ros1_bags(const std::vector<std::pair<std::string, std::string>>& bags,
                       const std::vector<BagRecord>& records);

}  // namespace lidarq::test
