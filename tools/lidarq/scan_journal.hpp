#pragma once
// The JSON Lines output of `lidarq scan`, written so that a killed run loses nothing and a
// resumed one duplicates nothing.
//
// Each record is appended to FILE itself with one write(2) of the whole line as soon as it is
// produced: a process killed at any point (kill -9 included) leaves every finished record in
// the file, and at worst a partial last line. The page cache holds what the disk has not, so a
// machine crash could lose recent records too: fdatasync runs at most once a second (about
// 5 ms each here, as much as scoring a frame on a GPU) and at close, bounding that loss to
// about a second of records, which --resume scores again. Resuming drops (truncates) a
// partial last line and keeps every complete one.

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "lidarq/result.hpp"
#include "record.hpp"

namespace lidarq::cli {

class ScanJournal {
 public:
  enum class Mode {
    create,     // FILE must be absent or empty
    overwrite,  // FILE is emptied (--force)
    resume,     // FILE's complete records are kept and returned (--resume)
  };

  ScanJournal() = default;
  ScanJournal(ScanJournal&& other) noexcept;
  ScanJournal& operator=(ScanJournal&& other) noexcept;
  ScanJournal(const ScanJournal&) = delete;
  ScanJournal& operator=(const ScanJournal&) = delete;
  /// Syncs and closes the file.
  ~ScanJournal();

  /// Checks the records already in a file before anything in it changes.
  using Check = std::function<Status(const std::vector<Json>& records)>;

  /// Opens `path` (empty: stdout, where only Mode::create makes sense). With Mode::resume,
  /// `existing` receives the records already in the file, in file order, once `check` (when
  /// set) accepts them; when it refuses, its error is returned and the file is left as it was
  /// (a partial last line included).
  static Result<ScanJournal> open(const std::string& path, Mode mode, std::vector<Json>* existing,
                                  const Check& check = {});

  /// Appends one record as one line.
  Status append(const Json& record);
  /// Syncs and closes; the first error of the run, if any, is returned.
  Status close();

  const std::string& path() const { return path_; }

 private:
  Status sync();

  std::string path_;  // empty: stdout
  int fd_ = -1;
  std::chrono::steady_clock::time_point last_sync_{};
};

/// A record as one line of text (paths need not be UTF-8: invalid bytes are replaced).
std::string dump_line(const Json& record);

/// Writes `text` to `path` atomically: into `path`.tmp, synced, then renamed over `path`, so a
/// reader never sees half a file and a crash leaves the old one or the new one.
Status write_file_atomically(const std::string& path, const std::string& text);

}  // namespace lidarq::cli
