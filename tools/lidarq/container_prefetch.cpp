#include "container_prefetch.hpp"

#include <algorithm>
#include <exception>
#include <new>
#include <utility>

#include <fmt/format.h>

namespace lidarq::cli {

ContainerFrames::ContainerFrames(const std::string& path, const FrameSetup& setup,
                                 const SourceOptions& options, int64_t first, std::size_t depth,
                                 Skip skip, KeepGoing keep_going)
    : path_(path),
      setup_(setup),
      options_(options),
      depth_(std::max<std::size_t>(1, depth)),
      skip_(std::move(skip)),
      keep_going_(std::move(keep_going)) {
  reader_ = std::thread([this, first] {
    auto queue = [&](InputFrame&& f) {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || ready_.size() < depth_; });
      if (stop_) return false;
      ready_.push_back(std::move(f));
      lock.unlock();
      changed_.notify_all();
      return true;
    };
    int64_t last = first;
    try {
      for_each_frame(path_, setup_, options_, first, [&](InputFrame& f) {
        last = f.frame_index;
        if (keep_going_ && !keep_going_()) return false;
        if (skip_ && skip_(f)) {
          std::lock_guard lock(mutex_);
          return !stop_;
        }
        return queue(std::move(f));
      });
    } catch (const std::exception& e) {
      // Not out of the thread (that would end the process): the input's last frame, an error.
      InputFrame f;
      f.container = true;
      f.frame_index = last + 1;
      f.image = fail(dynamic_cast<const std::bad_alloc*>(&e) ? Errc::out_of_memory : Errc::internal,
                     fmt::format("{}: reading stopped: {}", path_, e.what()));
      queue(std::move(f));
    }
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
