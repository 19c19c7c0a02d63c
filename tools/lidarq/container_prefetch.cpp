#include "container_prefetch.hpp"

#include <algorithm>
#include <utility>

namespace lidarq::cli {

ContainerFrames::ContainerFrames(const std::string& path, const FrameSetup& setup,
                                 const SourceOptions& options, int64_t first, std::size_t depth,
                                 Skip skip)
    : depth_(std::max<std::size_t>(1, depth)), skip_(std::move(skip)) {
  reader_ = std::thread([this, &path, &setup, &options, first] {
    for_each_frame(path, setup, options, first, [&](InputFrame& f) {
      if (skip_ && skip_(f)) {
        std::lock_guard lock(mutex_);
        return !stop_;
      }
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || ready_.size() < depth_; });
      if (stop_) return false;
      ready_.push_back(std::move(f));
      lock.unlock();
      changed_.notify_all();
      return true;
    });
    {
      std::lock_guard lock(mutex_);
      done_ = true;
    }
    changed_.notify_all();
  });
}

ContainerFrames::~ContainerFrames() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  reader_.join();
}

std::optional<InputFrame> ContainerFrames::next() {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return !ready_.empty() || done_; });
  if (ready_.empty()) return std::nullopt;
  InputFrame f = std::move(ready_.front());
  ready_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return f;
}

}  // namespace lidarq::cli
