#pragma once
// Progress of a scan on stderr: a bar with rate and ETA redrawn in place when stderr is a
// terminal; otherwise (a log file, CI) a plain line every 2 seconds, so logs stay readable.
// Captures and bags do not say how many frames they hold without being read, so when the
// inputs include them the line counts the frames done and the inputs done of all, and the bar
// and the ETA follow the inputs.

#include <chrono>
#include <cstddef>
#include <string>

namespace lidarq::cli {

class Progress {
 public:
  /// `total` inputs to score in this run, `containers` of them holding many frames;
  /// `terminal` chooses the bar (isatty(2) by default).
  explicit Progress(std::size_t total, int terminal = -1, std::size_t containers = 0);
  /// Counts one more frame done (a plain input: the input too) and redraws when it is time.
  void frame_done(bool of_container = false);
  /// Counts one more container input done and redraws when it is time.
  void container_done();
  /// Ends the display with a final line, `detail` appended.
  void finish(const std::string& detail = "");
  /// What a redraw shows: "3/10 frames  1.5 frames/s  ETA 5s", or with containers
  /// "120 frames  2/5 inputs  40.0 frames/s  ETA 9s".
  std::string status_text() const;

 private:
  void redraw();

  using Clock = std::chrono::steady_clock;
  std::size_t total_;
  std::size_t containers_;
  std::size_t frames_ = 0;  // frames done
  std::size_t inputs_ = 0;  // inputs done
  bool terminal_;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_draw_ = Clock::now();
};

/// "1h02m", "3m05s", "12s".
std::string format_duration(double seconds);

}  // namespace lidarq::cli
