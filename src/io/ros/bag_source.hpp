#pragma once
// What the three ROS containers share: each is a MessageReader (topics, then the messages of
// one topic in file order), and one BagFrameSource turns any of them into frames: it picks the
// topic, decodes each PointCloud2 and says where every frame and every error came from.

#include <algorithm>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "io/json_text.hpp"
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

/// The messages of one connection (ROS 1) or channel (MCAP): how many, and the first and last
/// receive time, from an index or a scan.
struct MessageStats {
  int64_t messages = 0;
  std::optional<int64_t> start, end;
  /// Adds n messages received between t0 and t1.
  void add(int64_t n, int64_t t0, int64_t t1) {
    messages += n;
    widen(t0, t1);
  }
  /// Widens the time range to [t0, t1].
  void widen(int64_t t0, int64_t t1) {
    start = start ? std::min(*start, t0) : t0;
    end = end ? std::max(*end, t1) : t1;
  }
};

/// The topics of a recording whose connections or channels are `defs` (id -> topic, type,
/// encoding) with `stats` per id; connections of one topic are summed. Sorted by name.
struct TopicDef {
  std::string topic, type;
  MessageEncoding encoding = MessageEncoding::ros1;
};
template <class Id>
std::vector<BagTopic> merge_topics(const std::map<Id, TopicDef>& defs,
                                   const std::map<Id, MessageStats>& stats) {
  std::map<std::string, BagTopic> by_name;
  for (const auto& [id, d] : defs) {
    auto& t = by_name[d.topic];
    t.name = d.topic;
    t.type = d.type;
    t.encoding = d.encoding;
    auto s = stats.find(id);
    if (s == stats.end()) continue;
    t.messages += s->second.messages;
    if (s->second.start) t.start_ns = t.start_ns ? std::min(*t.start_ns, *s->second.start) : *s->second.start;
    if (s->second.end) t.end_ns = t.end_ns ? std::max(*t.end_ns, *s->second.end) : *s->second.end;
  }
  std::vector<BagTopic> out;
  for (auto& [name, t] : by_name) out.push_back(std::move(t));
  return out;
}

/// Whether the chunk at `offset` may hold a message of `selected`: by the index's list of the
/// chunk's connections, and true for a chunk the index does not list (read it to be sure).
template <class Id>
bool chunk_may_hold(const std::map<uint64_t, std::set<Id>>& chunks, uint64_t offset,
                    const std::set<Id>& selected) {
  auto it = chunks.find(offset);
  if (it == chunks.end()) return true;
  return std::any_of(it->second.begin(), it->second.end(),
                     [&](Id c) { return selected.count(c) > 0; });
}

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
  /// Passes up to n messages of the topic without handing them out (FrameSource::skip_to):
  /// how many it passed, fewer at the end. A reader with an index passes whole chunks by their
  /// counts, unread; this default reads the messages (an unreadable chunk is passed, a fatal
  /// error returned).
  virtual Result<int64_t> skip(int64_t n) {
    return skip_chunks(n, [] { return std::optional<int64_t>(); }, [] { return Status{}; });
  }
  virtual bool fatal() const = 0;
  /// Where reading stopped after a fatal error (a byte offset), for the record.
  virtual uint64_t position() const = 0;
  /// Format-specific members of `lidarq info` ("indexed", "chunks", "compression", ...), as
  /// JSON members without braces; "" for none.
  virtual std::string summary_members() { return {}; }

 protected:
  /// skip() for a reader with an index: while the reader stands before a chunk whose count of
  /// the topic's messages `counted()` knows and no more than are left to pass, `pass()` moves
  /// past that chunk unread; the other messages are read and dropped.
  Result<int64_t> skip_chunks(int64_t n, const std::function<std::optional<int64_t>()>& counted,
                              const std::function<Status()>& pass) {
    int64_t done = 0;
    while (done < n) {
      if (auto k = counted(); k && *k <= n - done) {
        LIDARQ_TRY(pass());
        done += *k;
        continue;
      }
      auto more = drop_next();
      if (!more) return more.error();
      if (!*more) break;
      ++done;
    }
    return done;
  }

  /// Reads the next message and drops it: false at the end. An unreadable chunk is passed
  /// over; a fatal error is returned.
  Result<bool> drop_next() {
    while (true) {
      auto m = next();
      if (m) return m->has_value();
      if (fatal()) return m.error();
    }
  }
};

/// Frames of the PointCloud2 topic `options.topic` (empty: the only one) of `reader`, their
/// intensity from `options.intensity_field` when it names one (the records then carry it as
/// "intensity_field"); errors at open name the file and list the topics.
Result<std::unique_ptr<FrameSource>> make_bag_source(std::unique_ptr<MessageReader> reader,
                                                     const std::string& path,
                                                     const BagOptions& options);

// JSON string literals (io/json_text.hpp), as the records and summaries write them.
using io::append_json_string;
using io::json_string;

}  // namespace lidarq::ros
