#pragma once
// A folder of this benchmark process's own for the inputs it writes, removed at exit.

#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace lidarq::bench {

/// Made once: <temp>/lidarq-bench-<pid>, shared by every case that writes inputs (the e2e
/// PCD and .npy files, the bags). The static holding the path removes the folder in its
/// destructor (an atexit handler registered while it was being made would run after that
/// destructor, on a destroyed path).
inline const std::filesystem::path& scratch_dir() {
  struct Removed {
    std::filesystem::path dir;
    ~Removed() {
      std::error_code ec;
      if (!dir.empty()) std::filesystem::remove_all(dir, ec);
    }
  };
  static const Removed made = [] {
    auto d = std::filesystem::temp_directory_path() / ("lidarq-bench-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return Removed{d};
  }();
  return made.dir;
}

}  // namespace lidarq::bench
