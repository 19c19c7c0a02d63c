#include "scan_prefetch.hpp"

#include <algorithm>
#include <exception>
#include <new>

#include "lidarq/input_checks.hpp"

namespace lidarq::cli {

FramePrefetcher::FramePrefetcher(const std::vector<ScanInput>& inputs,
                                 const FrameSetup& setup, int depth, bool keep_points,
                                 int readers)
    : inputs_(inputs), depth_(depth > 0 ? static_cast<std::size_t>(depth) : 0), ready_(depth_) {
  const int threads = depth_ == 0 ? 0 : std::clamp(readers, 1, static_cast<int>(depth_));
  for (int k = 0; k <= threads; ++k) {
    // The caller alone (depth 0): its projection takes every core. With reader threads: a
    // thread each, the readers (and the caller) themselves being the parallelism.
    frame_readers_.push_back(std::make_unique<FrameReader>(setup, threads == 0 ? 0 : 1));
    frame_readers_.back()->keep_points(keep_points);
  }
  for (std::size_t k = 1; k < frame_readers_.size(); ++k)
    readers_.emplace_back([this, r = frame_readers_[k].get()] { run(*r); });
}

FramePrefetcher::~FramePrefetcher() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  for (auto& t : readers_) t.join();
}

void FramePrefetcher::run(FrameReader& reader) {
  std::unique_lock lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return stop_ || claimed_ >= inputs_.size() || claimable(); });
    if (stop_ || claimed_ >= inputs_.size()) return;
    load_claimed(lock, reader);
  }
}

void FramePrefetcher::load_claimed(std::unique_lock<std::mutex>& lock, FrameReader& reader) {
  const std::size_t i = claimed_++;
  lock.unlock();
  // The slot is filled whatever happens: an exception out of load (its error's own text
  // failing to allocate) would leave it empty and next() waiting on it for ever.
  Prefetched p{&inputs_[i], fail(Errc::out_of_memory, "out of memory")};
  try {
    p = load(reader, inputs_[i]);
  } catch (...) {
  }
  lock.lock();
  ready_[i % depth_].emplace(std::move(p));
  changed_.notify_all();
}

std::optional<Prefetched> FramePrefetcher::next() {
  if (taken_ >= inputs_.size()) return std::nullopt;
  if (depth_ == 0) return load(*frame_readers_.front(), inputs_[taken_++]);
  std::unique_lock lock(mutex_);
  std::optional<Prefetched>& slot = ready_[taken_ % depth_];
  while (!slot.has_value()) {
    if (claimable()) load_claimed(lock, *frame_readers_.front());  // its own, or one after
    else changed_.wait(lock);
  }
  Prefetched p = std::move(*slot);
  slot.reset();
  ++taken_;
  lock.unlock();
  changed_.notify_all();
  return p;
}

Prefetched FramePrefetcher::load(FrameReader& reader, const ScanInput& input) {
  LoadedFrame frame;
  {
    std::lock_guard lock(mutex_);
    if (!spare_.empty()) {
      frame = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  Status ok;
  try {
    ok = reader.load(input.path, frame);
  } catch (const std::exception& e) {  // on a reader thread, it would end the process
    ok = fail(dynamic_cast<const std::bad_alloc*>(&e) ? Errc::out_of_memory : Errc::internal,
              input.path + ": " + e.what());
  }
  if (!ok) return Prefetched{&input, ok.error()};
  return Prefetched{&input, std::move(frame)};
}

void FramePrefetcher::recycle(Prefetched&& done) {
  if (!done.frame) return;
  std::lock_guard lock(mutex_);
  // Enough for every frame in circulation (queued, being read, two in flight on the scorer);
  // any more would only hold memory.
  if (spare_.size() < depth_ + 3) spare_.push_back(std::move(done.frame).value());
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
