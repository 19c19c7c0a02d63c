#pragma once
// Whole-file reads and writes shared by the readers: one read into one buffer, and errors that
// start with the path and say what the system said.

#include <cstdint>
#include <string>
#include <string_view>

#include "lidarq/result.hpp"

namespace lidarq::io {

/// The whole file's bytes; "path: cannot open: No such file or directory", "path: cannot
/// read: Is a directory" and the like on failure (the path escaped by quote_bytes).
Result<std::string> read_file(const std::string& path);

/// Whether `path` names something a reader can open, with read_file's messages when not: a
/// missing path or a directory is said to be one before a reader is picked by extension.
Status check_file_path(const std::string& path);

/// Writes `bytes` to `path`, replacing it.
Status write_file(const std::string& path, std::string_view bytes);

/// A ring value read as a number, checked to be a finite integer in [0, 65535]; on failure
/// the message says what is wrong with it (without a location: the caller adds one).
Result<uint16_t> ring_from_number(double value);

}  // namespace lidarq::io
