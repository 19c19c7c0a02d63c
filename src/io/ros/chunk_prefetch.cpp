// ChunkPrefetch: one chunk loaded ahead on a second thread.

#include "io/ros/chunk_prefetch.hpp"

namespace lidarq::ros {

ChunkPrefetch::~ChunkPrefetch() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Result<std::string_view> ChunkPrefetch::take(uint64_t offset, std::optional<uint64_t> next) {
  const int other = 1 - current_;
  bool ahead = false;
  {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return !pending_; });  // the second thread leaves the slot alone
    ahead = ready_ && slots_[other].offset == offset;
    ready_ = false;
  }
  if (ahead) {
    current_ = other;
  } else {
    Slot& s = slots_[current_];
    s.offset = offset;
    s.chunk = load_(offset, s.raw, s.decompressor);
  }
  Result<std::string_view> out = slots_[current_].chunk;
  if (next) {
    {
      std::lock_guard lock(mutex_);
      slots_[1 - current_].offset = *next;
      pending_ = true;
    }
    if (!thread_.joinable()) thread_ = std::thread([this] { work(); });
    changed_.notify_all();
  }
  return out;
}

void ChunkPrefetch::work() {
  std::unique_lock lock(mutex_);
  while (true) {
    changed_.wait(lock, [&] { return stop_ || pending_; });
    if (stop_) return;
    Slot& s = slots_[1 - current_];
    const uint64_t offset = s.offset;
    lock.unlock();
    Result<std::string_view> chunk = load_(offset, s.raw, s.decompressor);
    lock.lock();
    s.chunk = std::move(chunk);
    pending_ = false;
    ready_ = true;
    changed_.notify_all();
  }
}

}  // namespace lidarq::ros
