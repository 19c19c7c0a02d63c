#pragma once
// Progress of a scan on stderr: a bar with rate and ETA redrawn in place when stderr is a
// terminal; otherwise (a log file, CI) a plain line every 2 seconds, so logs stay readable.

#include <chrono>
#include <cstddef>
#include <string>

namespace lidarq::cli {

class Progress {
 public:
  /// `total` frames to score in this run; `terminal` chooses the bar (isatty(2) by default).
  explicit Progress(std::size_t total, int terminal = -1);
  /// Counts one more frame done and redraws when it is time.
  void frame_done();
  /// Ends the display with a final line, `detail` appended.
  void finish(const std::string& detail = "");

 private:
  std::string status_text() const;

  using Clock = std::chrono::steady_clock;
  std::size_t total_;
  std::size_t done_ = 0;
  bool terminal_;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_draw_ = Clock::now();
};

/// "1h02m", "3m05s", "12s".
std::string format_duration(double seconds);

}  // namespace lidarq::cli
