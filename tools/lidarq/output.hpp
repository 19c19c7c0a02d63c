#pragma once
// Where JSON Lines go: stdout, or a file written as FILE.tmp and renamed when complete, so a
// reader of FILE never sees half a batch. Each line is flushed as soon as it is written.

#include <cstdio>
#include <string>

#include "lidarq/result.hpp"

namespace lidarq::cli {

class JsonlSink {
 public:
  JsonlSink() = default;
  JsonlSink(const JsonlSink&) = delete;
  JsonlSink& operator=(const JsonlSink&) = delete;
  /// Removes the temporary file unless commit() succeeded.
  ~JsonlSink();

  /// Starts writing to `path`.tmp, or to stdout when `path` is empty.
  Status open(const std::string& path);
  /// Writes one line and flushes it.
  Status write(const std::string& line);
  /// Closes the file and renames it into place (nothing to do for stdout).
  Status commit();

 private:
  std::string path_;  // empty: stdout
  std::string tmp_;
  std::FILE* file_ = nullptr;
};

}  // namespace lidarq::cli
