#pragma once
// Chunks read and decompressed on a second thread, one ahead of the reader: while the messages
// of chunk k are decoded, chunk k+1 (the next one the index says holds the topic) is read and
// decompressed. At most one chunk is held beyond the one being read, so memory stays that of
// two chunks.

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>

#include "io/ros/byte_buffer.hpp"
#include "io/ros/decompress.hpp"
#include "lidarq/result.hpp"

namespace lidarq::ros {

class ChunkPrefetch {
 public:
  /// Reads the chunk at a byte offset into `raw` and decompresses it with `d`: the chunk's
  /// records, in `raw` or `d`'s buffer. Called on either thread: it must touch nothing else
  /// that changes.
  using Load = std::function<Result<std::string_view>(uint64_t offset, ByteBuffer& raw,
                                                      Decompressor& d)>;

  explicit ChunkPrefetch(Load load) : load_(std::move(load)) {}
  ChunkPrefetch(const ChunkPrefetch&) = delete;
  ChunkPrefetch& operator=(const ChunkPrefetch&) = delete;
  ~ChunkPrefetch();

  /// The chunk at `offset` (the one loaded ahead when it is that one, else loaded now), valid
  /// until the next call; then starts loading `next`, if any, on the second thread.
  Result<std::string_view> take(uint64_t offset, std::optional<uint64_t> next);

 private:
  struct Slot {
    ByteBuffer raw;
    Decompressor decompressor;
    uint64_t offset = 0;
    Result<std::string_view> chunk = Error{};
  };
  void work();

  Load load_;
  Slot slots_[2];
  int current_ = 0;  // the slot handed out; the other is the second thread's
  std::mutex mutex_;
  std::condition_variable changed_;
  bool pending_ = false;  // the other slot is being loaded (or waits to be)
  bool ready_ = false;    // the other slot holds a loaded chunk
  bool stop_ = false;
  std::thread thread_;  // started by the first take that has a next chunk
};

}  // namespace lidarq::ros
