#pragma once
// The frames of one container (capture, bag) read, decoded and projected on a thread of their
// own, at most `depth` ahead of the caller, so that `lidarq scan` scores frame k while frame
// k+1 is read: the container counterpart of FramePrefetcher (scan_prefetch.hpp).

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "source_frames.hpp"

namespace lidarq::cli {

class ContainerFrames {
 public:
  /// Which frames to leave out (already recorded): called on the reading thread.
  using Skip = std::function<bool(const InputFrame&)>;
  /// Whether to read on (false after a signal): asked on the reading thread at every frame,
  /// skipped ones included, so a stop is seen while done frames are passed over.
  using KeepGoing = std::function<bool()>;

  /// Starts reading `path` from frame `first` on (for_each_frame's arguments, copied: the
  /// reading thread holds its own; `skip` and `keep_going` may be empty).
  ContainerFrames(const std::string& path, const FrameSetup& setup, const SourceOptions& options,
                  int64_t first, std::size_t depth, Skip skip, KeepGoing keep_going = nullptr);
  ContainerFrames(const ContainerFrames&) = delete;
  ContainerFrames& operator=(const ContainerFrames&) = delete;
  /// Stops reading after the frame being read and joins the thread.
  ~ContainerFrames();

  /// The next frame in the container's order (errors included, as for_each_frame gives
  /// them, and an exception on the reading thread as an error frame that ends the input);
  /// nullopt after the last.
  std::optional<InputFrame> next();

 private:
  const std::string path_;
  const FrameSetup setup_;
  const SourceOptions options_;
  const std::size_t depth_;
  Skip skip_;
  KeepGoing keep_going_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<InputFrame> ready_;
  bool done_ = false;  // the reader has given its last frame
  bool stop_ = false;  // the caller wants no more
  std::thread reader_;
};

}  // namespace lidarq::cli
