#include "scan_prefetch.hpp"

namespace lidarq::cli {

FramePrefetcher::FramePrefetcher(const std::vector<ScanInput>& inputs,
                                 const FrameSetup& setup, int depth)
    : inputs_(inputs),
      setup_(setup),
      depth_(depth > 0 ? static_cast<std::size_t>(depth) : 0),
      frame_reader_(setup) {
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
  Result<Ticket> ticket = fail(Errc::internal, "not started");
  if (p.frame) ticket = scorer_.start(p.frame->image, config_);
  frames_.push_back({std::move(p), std::move(ticket)});
}

std::pair<Prefetched, ScoredFrame> InFlightFrames::collect() {
  Started s = std::move(frames_.front());
  frames_.pop_front();
  ScoredFrame scored;
  if (!s.frame.frame) return {std::move(s.frame), std::move(scored)};  // its error is the load's
  if (s.ticket) scored = scorer_.collect_frame(*s.ticket);
  else scored.score = s.ticket.error();
  return {std::move(s.frame), std::move(scored)};
}

}  // namespace lidarq::cli
