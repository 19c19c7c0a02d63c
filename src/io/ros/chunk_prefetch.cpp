// ChunkPrefetch: up to `depth` chunks loaded ahead on a few worker threads.

#include "io/ros/chunk_prefetch.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <new>

namespace lidarq::ros {

namespace {

std::atomic<int> g_depth{-1}, g_threads{-1};  // set_prefetch_shape's override; -1: none

// Slots of closed readers kept for the next one (a split bag's next file, the next bag of a
// scan): their buffers are already mapped and their decompression contexts made, where glibc
// hands buffers this large back to the system and fresh ones cost a page fault per 4 KiB:
// reopening a bag of ten 2 MB lz4 messages, 3 ahead, took 155k faults and twice the CPU time
// without the pool, 66k with it (as one ahead does without), on this 2-core VM. At
// most kPoolSlots (one reader's), each of at most kPoolSlotBytes: 64 MiB at most retained.
constexpr std::size_t kPoolSlots = 4;
constexpr std::size_t kPoolSlotBytes = std::size_t{16} << 20;
std::mutex g_pool_mutex;

}  // namespace

PrefetchShape default_prefetch_shape() {
  if (const int d = g_depth.load(); d >= 0) return {d, g_threads.load()};
  // LIDARQ_BAG_PREFETCH=depth,threads (e.g. "1,1": the earlier one chunk ahead on one thread;
  // "0,0": none), for timing shapes against each other on a given machine.
  if (const char* env = std::getenv("LIDARQ_BAG_PREFETCH")) {
    int d = 0, t = 0;
    if (std::sscanf(env, "%d,%d", &d, &t) == 2 && d >= 0 && t >= 0) return {d, t};
  }
  // Three ahead keeps two or three cores decompressing while the reader decodes; the reader's
  // own thread takes the rest of a core.
  constexpr int kDepth = 3;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return {kDepth, std::min(kDepth, cores)};
}

void set_prefetch_shape(std::optional<PrefetchShape> shape) {
  g_threads = shape ? shape->threads : -1;
  g_depth = shape ? shape->depth : -1;
}

namespace {
template <class Slot>
std::vector<std::unique_ptr<Slot>>& pool() {
  static std::vector<std::unique_ptr<Slot>> slots;
  return slots;
}
}  // namespace

std::unique_ptr<ChunkPrefetch::Slot> ChunkPrefetch::acquire() {
  {
    std::lock_guard lock(g_pool_mutex);
    auto& slots = pool<Slot>();
    if (!slots.empty()) {
      auto s = std::move(slots.back());
      slots.pop_back();
      return s;
    }
  }
  return std::make_unique<Slot>();
}

void ChunkPrefetch::release(std::unique_ptr<Slot> slot) {
  if (slot->raw.capacity() + slot->decompressor.capacity() > kPoolSlotBytes) return;
  *slot = Slot{std::move(slot->raw), std::move(slot->decompressor)};  // no chunk, no error text
  std::lock_guard lock(g_pool_mutex);
  if (pool<Slot>().size() < kPoolSlots) pool<Slot>().push_back(std::move(slot));
}

ChunkPrefetch::ChunkPrefetch(Load load, Next next, PrefetchShape shape)
    : load_(std::move(load)), next_(std::move(next)), shape_(shape) {
  shape_.depth = std::max(0, shape_.depth);
  shape_.threads = std::clamp(shape_.threads, shape_.depth > 0 ? 1 : 0, shape_.depth);
  for (int i = 0; i <= shape_.depth; ++i) slots_.push_back(acquire());
  wanted_.reserve(static_cast<std::size_t>(shape_.depth));
  threads_.reserve(static_cast<std::size_t>(shape_.threads));
}

ChunkPrefetch::~ChunkPrefetch() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  queued_.notify_all();
  for (auto& t : threads_) t.join();
  for (auto& s : slots_) release(std::move(s));
}

ChunkPrefetch::Slot* ChunkPrefetch::find(uint64_t offset) {
  for (auto& s : slots_)
    if (s.get() != held_ && !s->discard && s->offset == offset &&
        (s->state == State::queued || s->state == State::loading || s->state == State::ready))
      return s.get();
  return nullptr;
}

ChunkPrefetch::Slot* ChunkPrefetch::free_slot() {
  for (auto& s : slots_)
    if (s->state == State::free) return s.get();
  return nullptr;
}

void ChunkPrefetch::plan(const std::vector<uint64_t>& wanted) {
  // What is no longer wanted (the reader went elsewhere: a skip, a chunk it passed) is dropped;
  // a load in progress is dropped when it ends.
  for (auto& s : slots_) {
    if (s.get() == held_ || s->state == State::free) continue;
    if (std::find(wanted.begin(), wanted.end(), s->offset) != wanted.end() && !s->discard) continue;
    if (s->state == State::loading) s->discard = true;
    else s->state = State::free;
  }
  bool queued = false;
  for (uint64_t w : wanted) {
    if (find(w)) continue;
    Slot* s = free_slot();
    if (!s) break;  // no room now: the next take queues it
    s->offset = w;
    s->order = order_++;
    s->state = State::queued;
    queued = true;
  }
  if (!queued) return;
  while (static_cast<int>(threads_.size()) < shape_.threads) threads_.emplace_back([this] { work(); });
  queued_.notify_all();
}

Result<std::string_view> ChunkPrefetch::take(uint64_t offset) {
  std::vector<uint64_t>& wanted = wanted_;  // reused: a take allocates nothing
  wanted.clear();
  for (uint64_t at = offset; static_cast<int>(wanted.size()) < shape_.depth;) {
    auto n = next_(at);
    if (!n) break;
    wanted.push_back(at = *n);
  }
  Slot* s = nullptr;
  bool load_here = false;
  {
    std::unique_lock lock(mutex_);
    if (held_) held_->state = State::free;
    held_ = nullptr;
    s = find(offset);
    if (!s) {
      // At most depth slots are queued, loading or ready: the one just released is free.
      s = free_slot();
      s->offset = offset;
      load_here = true;
    } else if (s->state == State::queued) {
      load_here = true;  // no worker has it yet: loaded here, the workers start on the next ones
    }
    held_ = s;
    if (load_here) s->state = State::held;
    plan(wanted);
    if (!load_here) loaded_.wait(lock, [&] { return s->state == State::ready; });
    s->state = State::held;
  }
  // The held slot is this thread's alone: no worker takes a slot that is not queued.
  if (load_here) s->chunk = load_(offset, s->raw, s->decompressor);
  return s->chunk;
}

void ChunkPrefetch::work() {
  std::unique_lock lock(mutex_);
  while (true) {
    Slot* s = nullptr;
    queued_.wait(lock, [&] {
      if (stop_) return true;
      for (auto& slot : slots_)
        if (slot->state == State::queued && (!s || slot->order < s->order)) s = slot.get();
      return s != nullptr;
    });
    if (stop_) return;
    s->state = State::loading;
    const uint64_t offset = s->offset;
    lock.unlock();
    Result<std::string_view> chunk = Error{};
    try {
      chunk = load_(offset, s->raw, s->decompressor);
    } catch (const std::bad_alloc&) {
      // Not thrown out of a worker (that would end the process): the reader's error for this
      // chunk, where loading it on the reader's own thread would have thrown to the caller.
      chunk = fail(Errc::out_of_memory, "out of memory loading the chunk");
    } catch (const std::exception& e) {
      chunk = fail(Errc::internal, std::string("loading the chunk: ") + e.what());
    }
    lock.lock();
    s->chunk = std::move(chunk);
    s->state = s->discard ? State::free : State::ready;
    s->discard = false;
    loaded_ahead_.fetch_add(1, std::memory_order_relaxed);
    loaded_.notify_all();
  }
}

}  // namespace lidarq::ros
