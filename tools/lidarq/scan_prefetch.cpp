#include "scan_prefetch.hpp"

#include "lidarq/input_checks.hpp"

namespace lidarq::cli {

FramePrefetcher::FramePrefetcher(const std::vector<ScanInput>& inputs,
                                 const FrameSetup& setup, int depth, bool keep_points)
    : inputs_(inputs),
      setup_(setup),
      depth_(depth > 0 ? static_cast<std::size_t>(depth) : 0),
      frame_reader_(setup) {
  frame_reader_.keep_points(keep_points);
  if (depth_ > 0) reader_ = std::thread([this] { run(); });
}

FramePrefetcher::~FramePrefetcher() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (reader_.joinable()) reader_.join();
}

void FramePrefetcher::run() {
  for (const ScanInput& input : inputs_) {
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || ready_.size() < depth_; });
      if (stop_) return;
    }
    Prefetched p = load(input);
    {
      std::lock_guard lock(mutex_);
      ready_.push_back(std::move(p));
    }
    changed_.notify_all();
  }
}

std::optional<Prefetched> FramePrefetcher::next() {
  if (taken_ >= inputs_.size()) return std::nullopt;
  const ScanInput& input = inputs_[taken_++];
  if (depth_ == 0) return load(input);
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return !ready_.empty(); });
  Prefetched p = std::move(ready_.front());
  ready_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return p;
}

Prefetched FramePrefetcher::load(const ScanInput& input) {
  LoadedFrame frame;
  {
    std::lock_guard lock(mutex_);
    if (!spare_.empty()) {
      frame = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  auto ok = frame_reader_.load(input.path, frame);
  if (!ok) return Prefetched{&input, ok.error()};
  return Prefetched{&input, std::move(frame)};
}

void FramePrefetcher::recycle(Prefetched&& done) {
  if (!done.frame) return;
  std::lock_guard lock(mutex_);
  // Enough for every frame in circulation (queued, being read, being scored); any more would
  // only hold memory.
  if (spare_.size() < depth_ + 2) spare_.push_back(std::move(done.frame).value());
}

void InFlightFrames::start(Prefetched p) {
  // In the queue first: start_points keeps a pointer to the frame until it is collected
  // (a deque's elements stay put as it grows).
  Started& s = frames_.emplace_back(Started{std::move(p), fail(Errc::internal, "not started")});
  if (!s.frame.frame) return;
  SetupFrame& frame = *s.frame.frame;
  // A cloud the reader kept unprojected (range images come projected: projected is false).
  s.points = points_setup_ && frame.projected && frame.cloud;
  s.ticket = s.points ? scorer_.start_points(frame, points_setup_->geometry, config_)
                      : scorer_.start(frame.image, config_);
}

std::pair<Prefetched, ScoredFrame> InFlightFrames::collect() {
  ScoredFrame scored;
  Started& front = frames_.front();
  if (front.frame.frame) {  // else its error is the load's
    // Collected in place: the scorer fills the frame's image and statistics (start_points).
    if (front.ticket) scored = scorer_.collect_frame(*front.ticket);
    else scored.score = front.ticket.error();
    // The input checks need the projection's statistics, known only now.
    if (front.points && scored.score)
      front.frame.frame->warnings =
          check_cloud(*front.frame.frame->cloud, *points_setup_, front.frame.frame->stats);
  }
  Started s = std::move(front);
  frames_.pop_front();
  return {std::move(s.frame), std::move(scored)};
}

}  // namespace lidarq::cli
