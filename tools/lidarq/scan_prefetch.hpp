#pragma once
// The reader side of `lidarq scan`'s pipeline: threads that read and project the next frames
// while the scorer works on the current one, each reader a frame of its own (frames come out
// in input order whatever order they finish in), at most `depth` frames ahead so memory stays
// bounded (a projected 64 x 2048 frame is about 1 MB, its cloud about 2 MB). Frames handed
// back through recycle() are read into again, so a steady scan allocates no frame.
//
// The caller reads too: while the frame it asks for is not ready, next() reads the next
// unclaimed one itself, so a scorer waiting on the readers does their work instead of idling,
// and scan needs a reader thread per core less one. With a reader per core beside the scorer,
// three threads shared two cores: the scorer got two thirds of one, fell behind, the readers
// filled the queue and waited, and a core idled (1000 KITTI frames on 2 cores: 1.71-1.81 s
// with two readers, 1.41-1.43 s with one reader and the caller reading, bench/RESULTS.md
// round 5).

#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "frame_loader.hpp"
#include "lidarq/fallback_scorer.hpp"
#include "lidarq/frame_reader.hpp"
#include "scan_inputs.hpp"

namespace lidarq::cli {

/// A frame as the reader left it: loaded, or the error that stopped it.
struct Prefetched {
  const ScanInput* input = nullptr;
  Result<LoadedFrame> frame = fail(Errc::internal, "not loaded");
};

class FramePrefetcher {
 public:
  /// Starts loading `inputs` on `readers` threads (at least 1, at most `depth`), next()'s
  /// caller reading with them while it waits; depth 0 loads each frame in next() instead (no
  /// thread). `inputs` and `setup` must outlive the
  /// prefetcher. With `keep_points` clouds are left unprojected for the device
  /// (FrameReader::keep_points).
  FramePrefetcher(const std::vector<ScanInput>& inputs, const FrameSetup& setup, int depth,
                  bool keep_points = false, int readers = 1);
  FramePrefetcher(const FramePrefetcher&) = delete;
  FramePrefetcher& operator=(const FramePrefetcher&) = delete;
  /// Stops the readers after the frames they are loading and joins them.
  ~FramePrefetcher();

  /// The next frame in input order; nullopt after the last. Until it is ready, reads the
  /// next unclaimed inputs on the calling thread (as a reader thread would).
  std::optional<Prefetched> next();
  /// Gives a frame back once scored: its image's memory is read into next.
  void recycle(Prefetched&& done);

 private:
  // One reader thread: claims the next input while fewer than depth_ are ahead of next().
  void run(FrameReader& reader);
  // Whether an input may be claimed: one is left and fewer than depth_ are ahead of next().
  bool claimable() const { return claimed_ < inputs_.size() && claimed_ < taken_ + depth_; }
  // Claims input i under `lock`, loads it without the lock, and puts it in its slot.
  void load_claimed(std::unique_lock<std::mutex>& lock, FrameReader& reader);
  // Loads one input into a recycled frame (or a new one while none is spare).
  Prefetched load(FrameReader& reader, const ScanInput& input);

  const std::vector<ScanInput>& inputs_;
  const std::size_t depth_;
  std::size_t taken_ = 0;    // frames handed out by next() (written by its thread, under mutex_)
  std::size_t claimed_ = 0;  // inputs a reader has started on (guarded by mutex_)

  std::mutex mutex_;
  std::condition_variable changed_;
  // Loaded frames, input i in slot i % depth_ (at most depth_ are ahead of next()).
  std::vector<std::optional<Prefetched>> ready_;
  std::vector<LoadedFrame> spare_;  // recycled frames, read into next
  // next()'s caller's first, then one a reader thread: a FrameReader keeps its buffers and
  // projector between frames and runs one frame at a time.
  std::vector<std::unique_ptr<FrameReader>> frame_readers_;
  bool stop_ = false;
  std::vector<std::thread> readers_;
};

/// Frames started on the scorer and not yet collected, at most as many as it takes
/// (max_in_flight: two on Vulkan, one on the host backends), collected in start order.
class InFlightFrames {
 public:
  /// `scorer` and `config` must outlive this. With `points_setup` (which must outlive it too)
  /// the clouds a FramePrefetcher kept unprojected are projected by the scorer
  /// (start_points) and their input checks run once collected.
  InFlightFrames(FallbackScorer& scorer, const MetricConfig& config,
                 const FrameSetup* points_setup = nullptr)
      : scorer_(scorer), config_(config), points_setup_(points_setup) {}

  /// True when the scorer takes no more frames before the oldest is collected.
  bool full() const {
    return frames_.size() >= static_cast<std::size_t>(std::max(1, scorer_.max_in_flight()));
  }
  bool empty() const { return frames_.empty(); }
  /// Starts a frame (one that failed to load is kept as it is, to be reported in order).
  void start(Prefetched p);
  /// The oldest frame and its score: what the scorer says, or why it never started.
  std::pair<Prefetched, ScoredFrame> collect();

 private:
  struct Started {
    Prefetched frame;
    Result<Ticket> ticket;
    bool points = false;  // started with start_points
  };
  FallbackScorer& scorer_;
  const MetricConfig& config_;
  const FrameSetup* points_setup_;
  std::deque<Started> frames_;
};

}  // namespace lidarq::cli
