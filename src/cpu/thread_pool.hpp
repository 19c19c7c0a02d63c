#pragma once
// A fixed set of worker threads that run the items of one parallel loop at a time. The cpu
// scorer owns one for its lifetime, so scoring a frame starts no thread and allocates nothing.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace lidarq::cpu {

/// A non-owning reference to a callable `void(int item, int worker)`: a parallel loop's body
/// without std::function's allocation. The callable must outlive the call it is passed to.
class ItemFn {
 public:
  template <class F, class = std::enable_if_t<!std::is_same_v<std::decay_t<F>, ItemFn>>>
  ItemFn(F&& f)  // NOLINT(google-explicit-constructor): lambdas convert implicitly
      : object_(const_cast<void*>(static_cast<const void*>(&f))),
        call_([](void* o, int item, int worker) {
          (*static_cast<std::remove_reference_t<F>*>(o))(item, worker);
        }) {}
  void operator()(int item, int worker) const { call_(object_, item, worker); }

 private:
  void* object_;
  void (*call_)(void*, int, int);
};

class ThreadPool {
 public:
  /// `threads` workers in all, the calling thread included; 0 means hardware_concurrency.
  explicit ThreadPool(int threads = 0);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  /// Workers in all (the caller counts as worker 0).
  int size() const { return static_cast<int>(threads_.size()) + 1; }

  /// Runs fn(item, worker) for every item in [0, count), each item on whichever worker is free
  /// next, and returns when all are done. `worker` is in [0, size()) and identifies per-worker
  /// scratch space: no two items run on the same worker at once.
  void run(int count, ItemFn fn);

 private:
  void work(int worker);
  void drain(int worker, const ItemFn& fn, int count);

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  uint64_t generation_ = 0;
  bool stop_ = false;
  const ItemFn* fn_ = nullptr;
  int count_ = 0;
  int busy_ = 0;
  std::atomic<int> next_{0};
};

}  // namespace lidarq::cpu
