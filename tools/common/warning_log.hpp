#pragma once
// The stderr side of the records' "warnings": one line per kind per run, so a scan of 10,000
// frames without intensity says so once, not 10,000 times (every record still lists it).

#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "lidarq/frame_warning.hpp"

namespace lidarq::cli {

class WarningLog {
 public:
  /// `program` prefixes each line ("lidarq", "lidarq-monitor-replay").
  explicit WarningLog(std::string program = "lidarq") : program_(std::move(program)) {}
  /// Prints "<program>: <source>: warning: <message> [<kind>; once per run]" for each kind not
  /// printed before in this run. Thread-safe.
  void note(const std::string& source, const std::vector<FrameWarning>& warnings);

 private:
  std::string program_;
  std::mutex mutex_;
  std::set<std::string> printed_;
};

}  // namespace lidarq::cli
