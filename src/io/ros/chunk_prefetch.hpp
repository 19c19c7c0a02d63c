#pragma once
// Chunks read and decompressed ahead of the reader, on worker threads: while the messages of
// chunk k are decoded, chunks k+1 .. k+depth (the next ones the index says hold the topic) are
// read and decompressed, several at once where there are cores for it, so decompression is no
// longer capped by one core. At most `depth` chunks are held beyond the one being read, so
// memory stays that of depth + 1 chunks whatever the size of the file (and a closed reader's
// buffers, up to 4 x 16 MiB, are kept for the next reader).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include "io/ros/byte_buffer.hpp"
#include "io/ros/decompress.hpp"
#include "lidarq/result.hpp"

namespace lidarq::ros {

/// How far ahead and on how many threads chunks are loaded.
struct PrefetchShape {
  int depth = 0;    // chunks loaded ahead of the one being read; 0 loads each when it is taken
  int threads = 0;  // loading threads (at most depth)
};

/// The shape readers use: 3 chunks ahead on up to one thread per core (min 1, max 3), unless
/// set_prefetch_shape or the environment (LIDARQ_BAG_PREFETCH=depth,threads) says otherwise.
PrefetchShape default_prefetch_shape();
/// Overrides default_prefetch_shape for the readers opened after it (tests: depth 0 reads with
/// no prefetch at all, to compare with); nullopt restores the default.
void set_prefetch_shape(std::optional<PrefetchShape> shape);

class ChunkPrefetch {
 public:
  /// Reads the chunk at a byte offset into `raw` and decompresses it with `d`: the chunk's
  /// records, in `raw` or `d`'s buffer. Called on any thread, several at once: it must touch
  /// nothing else that changes.
  using Load = std::function<Result<std::string_view>(uint64_t offset, ByteBuffer& raw,
                                                      Decompressor& d)>;
  /// The chunk the reader reads after the one at `offset`, if any (called on the reader's
  /// thread only, inside take).
  using Next = std::function<std::optional<uint64_t>(uint64_t offset)>;

  ChunkPrefetch(Load load, Next next, PrefetchShape shape = default_prefetch_shape());
  ChunkPrefetch(const ChunkPrefetch&) = delete;
  ChunkPrefetch& operator=(const ChunkPrefetch&) = delete;
  /// Stops the threads; a load in progress finishes first (nothing is left running).
  ~ChunkPrefetch();

  /// The chunk at `offset` (the one loaded ahead when it is that one, else loaded now), valid
  /// until the next call; then the chunks `next` gives after it are loaded ahead, up to depth.
  Result<std::string_view> take(uint64_t offset);

  /// Chunks loaded by the worker threads so far (tests: the prefetch did run).
  int64_t loaded_ahead() const { return loaded_ahead_.load(std::memory_order_relaxed); }

 private:
  enum class State { free, queued, loading, ready, held };
  struct Slot {
    ByteBuffer raw;
    Decompressor decompressor;
    uint64_t offset = 0;
    uint64_t order = 0;    // queue position: the workers load the earliest first
    bool discard = false;  // loading, no longer wanted: freed when the load ends
    State state = State::free;
    Result<std::string_view> chunk = Error{};
  };
  static std::unique_ptr<Slot> acquire();
  static void release(std::unique_ptr<Slot> slot);
  Slot* find(uint64_t offset);
  Slot* free_slot();
  void plan(const std::vector<uint64_t>& wanted);
  void work();

  Load load_;
  Next next_;
  PrefetchShape shape_;
  std::vector<std::unique_ptr<Slot>> slots_;  // depth + 1: the one held, the ones ahead
  Slot* held_ = nullptr;                      // handed out by the last take
  std::vector<uint64_t> wanted_;              // take's chunks to load ahead, kept for the next
  uint64_t order_ = 0;
  std::mutex mutex_;
  std::condition_variable queued_, loaded_;  // a slot was queued (workers); one loaded (reader)
  bool stop_ = false;
  std::atomic<int64_t> loaded_ahead_{0};
  std::vector<std::thread> threads_;  // started by the first take that queues a chunk
};

}  // namespace lidarq::ros
