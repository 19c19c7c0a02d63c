#include "cpu/thread_pool.hpp"

namespace lidarq::cpu {

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::thread::hardware_concurrency());
  if (threads <= 0) threads = 1;
  threads_.reserve(static_cast<std::size_t>(threads - 1));
  for (int w = 1; w < threads; ++w) threads_.emplace_back([this, w] { work(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void ThreadPool::drain(int worker, const ItemFn& fn, int count) {
  for (int item; (item = next_.fetch_add(1, std::memory_order_relaxed)) < count;) fn(item, worker);
}

void ThreadPool::run(int count, ItemFn fn) {
  if (count <= 0) return;
  if (threads_.empty() || count == 1) {
    for (int item = 0; item < count; ++item) fn(item, 0);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    fn_ = &fn;
    count_ = count;
    next_.store(0, std::memory_order_relaxed);
    busy_ = static_cast<int>(threads_.size());
    ++generation_;
  }
  wake_.notify_all();
  drain(0, fn, count);
  std::unique_lock lock(mutex_);
  // Every worker must be out of drain() before next_ may be reset by the next run().
  done_.wait(lock, [this] { return busy_ == 0; });
  fn_ = nullptr;
}

void ThreadPool::work(int worker) {
  uint64_t seen = 0;
  for (;;) {
    const ItemFn* fn = nullptr;
    int count = 0;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      fn = fn_;
      count = count_;
    }
    drain(worker, *fn, count);
    std::lock_guard lock(mutex_);
    if (--busy_ == 0) done_.notify_one();
  }
}

}  // namespace lidarq::cpu
