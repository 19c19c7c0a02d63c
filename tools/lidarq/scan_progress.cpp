#include "scan_progress.hpp"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

namespace lidarq::cli {

std::string format_duration(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}h{:02}m", s / 3600, (s / 60) % 60);
  if (s >= 60) return fmt::format("{}m{:02}s", s / 60, s % 60);
  return fmt::format("{}s", s);
}

Progress::Progress(std::size_t total, int terminal, std::size_t containers)
    : total_(total),
      containers_(containers),
      terminal_(terminal < 0 ? ::isatty(STDERR_FILENO) == 1 : terminal != 0) {}

std::string Progress::status_text() const {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const double rate = elapsed > 0 ? frames_ / elapsed : 0;
  if (containers_ == 0) {
    const std::string eta = rate > 0 ? format_duration((total_ - inputs_) / rate) : "?";
    return fmt::format("{}/{} frames  {:.1f} frames/s  ETA {}", frames_, total_, rate, eta);
  }
  // The inputs' pace: a capture's frames are known only once it is read.
  const std::string eta =
      inputs_ > 0 && elapsed > 0 ? format_duration((total_ - inputs_) * elapsed / inputs_) : "?";
  return fmt::format("{} frames  {}/{} inputs  {:.1f} frames/s  ETA {}", frames_, inputs_, total_,
                     rate, eta);
}

void Progress::frame_done(bool of_container) {
  ++frames_;
  if (!of_container) ++inputs_;
  redraw();
}

void Progress::container_done() {
  ++inputs_;
  redraw();
}

void Progress::redraw() {
  const auto now = Clock::now();
  if (terminal_) {
    if (now - last_draw_ < std::chrono::milliseconds(100) && inputs_ < total_) return;
    constexpr int kWidth = 30;
    const int filled = total_ ? static_cast<int>(kWidth * inputs_ / total_) : kWidth;
    std::fprintf(stderr, "\r[%s%s] %s\x1b[K", std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), status_text().c_str());
  } else {
    if (now - last_draw_ < std::chrono::seconds(2)) return;
    std::fprintf(stderr, "lidarq: scan: %s\n", status_text().c_str());
  }
  std::fflush(stderr);
  last_draw_ = now;
}

void Progress::finish(const std::string& detail) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  if (terminal_) std::fputs("\r\x1b[K", stderr);
  const std::string inputs = containers_ ? fmt::format(" of {} inputs", inputs_) : "";
  std::fprintf(stderr, "lidarq: scan: %zu frames%s in %s (%.1f frames/s)%s%s\n", frames_,
               inputs.c_str(), format_duration(elapsed).c_str(),
               elapsed > 0 ? frames_ / elapsed : 0.0, detail.empty() ? "" : "; ", detail.c_str());
}

}  // namespace lidarq::cli
