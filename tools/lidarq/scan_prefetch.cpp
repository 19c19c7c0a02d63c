#include "scan_prefetch.hpp"

namespace lidarq::cli {

FramePrefetcher::FramePrefetcher(const std::vector<ScanInput>& inputs,
                                 const FrameSetup& setup, int depth)
    : inputs_(inputs), setup_(setup), depth_(depth > 0 ? static_cast<std::size_t>(depth) : 0) {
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
    Prefetched p{&input, load_frame(input.path, setup_)};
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
  if (depth_ == 0) return Prefetched{&input, load_frame(input.path, setup_)};
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return !ready_.empty(); });
  Prefetched p = std::move(ready_.front());
  ready_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return p;
}

}  // namespace lidarq::cli
