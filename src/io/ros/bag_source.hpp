#pragma once
// What the three ROS containers share: each is a MessageReader (topics, then the messages of
// one topic in file order), and one BagFrameSource turns any of them into frames: it picks the
// topic, decodes each PointCloud2 and says where every frame and every error came from.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "io/ros/pointcloud2.hpp"
#include "lidarq/frame_source.hpp"

namespace lidarq::ros {

/// A topic of a recording, as its index or a scan of it says.
struct BagTopic {
  std::string name;
  std::string type;
  MessageEncoding encoding = MessageEncoding::ros1;
  int64_t messages = 0;
  std::optional<int64_t> start_ns, end_ns;  // receive (log) times, when known
};

/// A message of the selected topic; `data` lives until the next call.
struct BagMessage {
  int64_t log_time_ns = 0;
  std::string_view data;
};

/// One container format, read front to back.
class MessageReader {
 public:
  virtual ~MessageReader() = default;
  /// FrameSource::kind(): "ros1-bag", "mcap", "rosbag2-sqlite".
  virtual std::string kind() const = 0;
  /// Every topic with its type and message count (from the index, or a scan without one).
  virtual Result<std::vector<BagTopic>> topics() = 0;
  /// Restricts next() to `topic` (one of topics()) and starts reading from the front.
  virtual Status select(const BagTopic& topic) = 0;
  /// The next message of the topic; nullopt at the end. An Error is a chunk or record that
  /// could not be read: fatal() says whether reading can go on after it.
  virtual Result<std::optional<BagMessage>> next() = 0;
  virtual bool fatal() const = 0;
  /// Where reading stopped after a fatal error (a byte offset), for the record.
  virtual uint64_t position() const = 0;
  /// Format-specific members of `lidarq info` ("indexed", "chunks", "compression", ...), as
  /// JSON members without braces; "" for none.
  virtual std::string summary_members() { return {}; }
};

/// Frames of the PointCloud2 topic `options.topic` (empty: the only one) of `reader`; errors at
/// open name the file and list the topics.
Result<std::unique_ptr<FrameSource>> make_bag_source(std::unique_ptr<MessageReader> reader,
                                                     const std::string& path,
                                                     const BagOptions& options);

/// A JSON string literal of `s` (quote_bytes'd, escaped).
std::string json_string(std::string_view s);

}  // namespace lidarq::ros
