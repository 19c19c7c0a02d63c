#pragma once
// rosbag2's SQLite storage (a .db3 file; a bag directory names its files in metadata.yaml):
// tables topics(id, name, type, serialization_format) and messages(id, topic_id, timestamp,
// data), CDR messages, read row by row through libsqlite3.

#include <memory>
#include <string>
#include <string_view>

#include "io/ros/bag_source.hpp"

namespace lidarq::ros {

/// True when `head` starts with "SQLite format 3\0".
bool is_sqlite(std::string_view head);

/// Opens a .db3 file read-only; errors have no location.
Result<std::unique_ptr<MessageReader>> open_rosbag2_sqlite(const std::string& path);

/// The storage files of a rosbag2 directory in order (relative_file_paths of its
/// metadata.yaml, joined to the directory). Errors say what the metadata lacks.
Result<std::vector<std::string>> rosbag2_files(const std::string& dir);

}  // namespace lidarq::ros
