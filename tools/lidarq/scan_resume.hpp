#pragma once
// What a resumed scan has done already, from the records of its output: plain files by
// source, frames of a capture or bag by source, topic and frame_index (a bag read with another
// --topic is other frames).

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <tuple>

#include "record.hpp"

namespace lidarq::cli {

class DoneFrames {
 public:
  /// Notes a record of the output.
  void add(const Json& record);
  /// Whether the plain file `source` has its record.
  bool has_file(const std::string& source) const { return files_.count(source) > 0; }
  /// Whether frame `index` of `source` has its record; `record_fields` is the frame's (its
  /// "topic", for a bag).
  bool has_frame(const std::string& source, const std::string& record_fields,
                 int64_t index) const;
  /// Where reading `source` may start (FrameSource::skip_to): the last frame of the run of
  /// done frames 0, 1, ... (read again, not recorded twice, so that a source whose frames are
  /// all done still opens and ends cleanly), when the done frames are of one topic, and that
  /// is the `topic` asked for (empty: the source's only one); else 0.
  int64_t first_to_read(const std::string& source, const std::string& topic) const;

 private:
  std::set<std::string> files_;
  std::set<std::tuple<std::string, std::string, int64_t>> frames_;  // source, topic, index
  std::map<std::string, std::set<std::string>> topics_;              // source -> topics
};

}  // namespace lidarq::cli
