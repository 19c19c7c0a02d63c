// Chunks loaded ahead on worker threads (src/io/ros/chunk_prefetch): the chunks and errors come
// back in the reader's order whatever the depth and thread count, never more than `depth` are
// loaded ahead, a reader that jumps is served, and destruction mid-read joins. Then whole bags
// read with the default prefetch give exactly what reading with none gives, bad chunks
// included. Run under ThreadSanitizer by tools/tsan.sh.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "io/ros/chunk_prefetch.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "support/bag_fixtures.hpp"
#include "support/ros_writers.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using ros::ChunkPrefetch;
using ros::PrefetchShape;

constexpr uint64_t kChunks = 40;

/// A fake file of kChunks chunks at offsets 0, 1, ...: chunk k is "chunk-k" repeated, and the
/// chunks in `bad` fail to load. Counts the loads running at once and checks none is more
/// than `depth` ahead of the chunk the reader holds.
struct FakeFile {
  std::vector<uint64_t> bad;
  int depth = 0;
  std::chrono::microseconds delay{0};
  std::atomic<uint64_t> reader_at{0};
  std::atomic<int> running{0}, most_running{0}, too_far{0};

  Result<std::string_view> load(uint64_t offset, ros::ByteBuffer& raw, ros::Decompressor&) {
    const int now = ++running;
    for (int m = most_running; now > m && !most_running.compare_exchange_weak(m, now);) {
    }
    if (offset > reader_at + static_cast<uint64_t>(depth)) ++too_far;
    if (delay.count() > 0) std::this_thread::sleep_for(delay * static_cast<int>(1 + offset % 3));
    --running;
    if (std::find(bad.begin(), bad.end(), offset) != bad.end())
      return fail(Errc::parse, fmt::format("chunk {} is bad", offset));
    const std::string text = fmt::format("chunk-{}:", offset);
    const std::size_t n = text.size() * (1 + offset % 5);
    char* p = raw.resize(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = text[i % text.size()];
    return raw.view();
  }
};

std::string expected(uint64_t offset, const std::vector<uint64_t>& bad) {
  if (std::find(bad.begin(), bad.end(), offset) != bad.end())
    return fmt::format("error: chunk {} is bad", offset);
  std::string out;
  const std::string text = fmt::format("chunk-{}:", offset);
  for (uint64_t i = 0; i < 1 + offset % 5; ++i) out += text;
  return out;
}

/// The chunks taken at `offsets` in turn, each as its text or "error: ...".
std::vector<std::string> take_all(FakeFile& file, PrefetchShape shape,
                                  const std::vector<uint64_t>& offsets, bool expect_ahead = false) {
  file.depth = shape.depth;
  ChunkPrefetch prefetch(
      [&](uint64_t at, ros::ByteBuffer& raw, ros::Decompressor& d) { return file.load(at, raw, d); },
      [](uint64_t at) -> std::optional<uint64_t> {
        if (at + 1 >= kChunks) return std::nullopt;
        return at + 1;
      },
      shape);
  std::vector<std::string> out;
  for (uint64_t at : offsets) {
    file.reader_at = at;
    auto got = prefetch.take(at);
    out.push_back(got ? std::string(*got) : "error: " + got.error().message);
  }
  if (expect_ahead && shape.depth > 0) {
    EXPECT_GT(prefetch.loaded_ahead(), 0) << "the workers loaded chunks";
  }
  return out;
}

const PrefetchShape kShapes[] = {{0, 0}, {1, 1}, {2, 1}, {3, 2}, {3, 3}, {8, 4}};

/// The chunks at `order` taken with every shape: each as loading it alone gives, bad ones as
/// their errors. A reader going forward (`sequential`) has no chunk loaded beyond depth ahead.
void expect_taken_in_order(const std::vector<uint64_t>& order, const std::vector<uint64_t>& bad,
                           bool sequential) {
  std::vector<std::string> want;
  for (uint64_t k : order) want.push_back(expected(k, bad));
  for (const auto& shape : kShapes) {
    SCOPED_TRACE(fmt::format("depth {} threads {}", shape.depth, shape.threads));
    FakeFile file;
    file.bad = bad;
    file.delay = std::chrono::microseconds(200);
    EXPECT_EQ(take_all(file, shape, order, sequential), want);
    if (sequential) EXPECT_EQ(file.too_far, 0) << "a chunk was loaded more than depth ahead";
    EXPECT_LE(file.most_running, std::max(1, shape.threads + 1))
        << "the workers and the reader, no more";
  }
}

TEST(ChunkPrefetch, ChunksAndErrorsComeInTheReadersOrderWhateverTheShape) {
  std::vector<uint64_t> order;
  for (uint64_t k = 0; k < kChunks; ++k) order.push_back(k);
  expect_taken_in_order(order, {3, 4, 17, kChunks - 1}, true);
}

TEST(ChunkPrefetch, AReaderThatJumpsOrGoesBackIsServed) {
  // A skip passes chunks unread (dropping what was loaded for them); a reopened topic starts
  // again from the front.
  expect_taken_in_order({0, 1, 2, 9, 10, 11, 30, 31, 5, 6, 7, 8, 39, 0, 1, 20}, {10, 31}, false);
}

TEST(ChunkPrefetch, DestructionMidReadJoinsTheWorkers) {
  for (const auto& shape : kShapes) {
    for (int taken = 0; taken < 3; ++taken) {
      SCOPED_TRACE(fmt::format("depth {} threads {} after {} takes", shape.depth, shape.threads, taken));
      FakeFile file;
      file.delay = std::chrono::microseconds(2000);  // loads still running when it is destroyed
      std::vector<uint64_t> order;
      for (int k = 0; k < taken; ++k) order.push_back(static_cast<uint64_t>(k));
      take_all(file, shape, order);
      EXPECT_EQ(file.running, 0) << "no load outlives the prefetch";
    }
  }
}

// ---------------------------------------------------------------- whole bags

/// A frame or an error as one comparable line.
std::vector<std::string> read_through(const std::string& path) {
  auto source = open_frame_source(path, default_frame_setup());
  EXPECT_TRUE(source.ok()) << source.error().message;
  std::vector<std::string> out;
  if (!source) return out;
  while (auto f = (*source)->next()) {
    if (!f->ok()) {
      out.push_back("error: " + f->error().message);
      continue;
    }
    const auto& cloud = std::get<PointCloud>((*f)->frame);
    std::string line = fmt::format("{} {} {} ", (*f)->frame_index, (*f)->record_fields, cloud.size());
    for (const auto* v : {&cloud.x, &cloud.y, &cloud.z, &cloud.intensity})
      line.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(float));
    line.append(reinterpret_cast<const char*>(cloud.ring.data()), cloud.ring.size() * sizeof(uint16_t));
    out.push_back(std::move(line));
  }
  return out;
}

/// `path` read with no prefetch and with several shapes: the same frames and errors.
void expect_prefetch_reads_as_none(const std::string& path, int want_errors) {
  SCOPED_TRACE(path);
  ros::set_prefetch_shape(PrefetchShape{0, 0});
  const auto plain = read_through(path);
  int errors = 0;
  for (const auto& line : plain) errors += line.rfind("error: ", 0) == 0;
  EXPECT_EQ(errors, want_errors);
  for (const auto& shape : {PrefetchShape{1, 1}, PrefetchShape{3, 2}, PrefetchShape{3, 3}}) {
    SCOPED_TRACE(fmt::format("depth {} threads {}", shape.depth, shape.threads));
    ros::set_prefetch_shape(shape);
    EXPECT_TRUE(read_through(path) == plain);
  }
  ros::set_prefetch_shape(std::nullopt);
  EXPECT_TRUE(read_through(path) == plain) << "the default shape";
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// The byte offsets of the MCAP records of opcode `op`.
std::vector<std::size_t> mcap_records(const std::string& bytes, uint8_t op) {
  std::vector<std::size_t> out;
  for (std::size_t at = 8; at + 9 <= bytes.size();) {
    uint64_t len = 0;
    std::memcpy(&len, bytes.data() + at + 1, 8);
    if (static_cast<uint8_t>(bytes[at]) == op) out.push_back(at);
    at += 9 + len;
  }
  return out;
}

/// The three test frames four times over (a second apart), with /chatter between.
std::vector<test::BagRecord> twelve_frames() {
  std::vector<test::BagRecord> records;
  for (int round = 0; round < 4; ++round)
    for (auto r : test::records_of(test::test_frames(), ros::MessageEncoding::cdr)) {
      r.time_ns += round * 1000000000LL;
      records.push_back(r);
    }
  return records;
}

TEST(ChunkPrefetch, McapReadsAsWithNoPrefetchBadChunksIncluded) {
  LIDARQ_REQUIRE_DATA();
  // Twelve frames, a chunk each (and one for each /chatter message between).
  const auto records = twelve_frames();
  for (const char* compression : {"zstd", "lz4", ""}) {
    const std::string path = test::write_mcap(fmt::format("prefetch_{}.mcap", compression), records,
                                              {.compression = compression, .messages_per_chunk = 1});
    expect_prefetch_reads_as_none(path, 0);
  }
  // Uncompressed chunks: spoil the points of frames 2, 3 and 9 (chunks 4, 6, 18) so their CRCs
  // fail.
  const std::string path = test::write_mcap("prefetch_bad.mcap", records,
                                            {.compression = "", .messages_per_chunk = 1});
  std::string bytes = read_bytes(path);
  const auto chunks = mcap_records(bytes, 0x06);
  ASSERT_EQ(chunks.size(), records.size());
  for (std::size_t k : {4, 6, 18}) bytes[chunks[k] + 4000] ^= 0x40;
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  expect_prefetch_reads_as_none(path, 3);
}

TEST(ChunkPrefetch, Ros1BagReadsAsWithNoPrefetchBadChunksIncluded) {
  LIDARQ_REQUIRE_DATA();
  const std::string good = test::ros1_fixture("lz4");
  ASSERT_FALSE(good.empty());
  expect_prefetch_reads_as_none(good, 0);
  // The second chunk's compressed bytes spoilt.
  std::string bytes = read_bytes(good);
  std::size_t chunk = bytes.find("compression=lz4");
  chunk = bytes.find("compression=lz4", chunk + 1);
  ASSERT_NE(chunk, std::string::npos);
  for (int k = 0; k < 64; ++k) bytes[chunk + 200 + k] = static_cast<char>(k * 37);
  const std::string path = test::fixture("prefetch_bad_lz4.bag");
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  expect_prefetch_reads_as_none(path, 1);
}

TEST(ChunkPrefetch, ABagClosedMidReadJoinsCleanly) {
  LIDARQ_REQUIRE_DATA();
  const auto records = twelve_frames();
  const std::string path = test::write_mcap("prefetch_close.mcap", records,
                                            {.compression = "zstd", .messages_per_chunk = 1});
  ros::set_prefetch_shape(PrefetchShape{3, 3});
  for (int frames = 0; frames < 4; ++frames) {
    auto source = open_frame_source(path, default_frame_setup());
    ASSERT_TRUE(source.ok());
    for (int k = 0; k < frames; ++k) ASSERT_TRUE((*source)->next().has_value());
  }  // each closed with chunks still loading ahead
  ros::set_prefetch_shape(std::nullopt);
}

}  // namespace
}  // namespace lidarq
