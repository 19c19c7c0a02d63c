// The MCAP reader. Every record is `uint8 opcode, uint64 length, content`; strings are
// `uint32 length, bytes`, maps `uint32 byte length, entries`.

#include "io/ros/mcap.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "io/ros/byte_cursor.hpp"
#include "io/ros/chunk_prefetch.hpp"
#include "io/ros/decompress.hpp"
#include "io/ros/input_file.hpp"

namespace lidarq::ros {

namespace {

enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kDataEnd = 0x0F,
};

constexpr uint64_t kFooterRecord = 1 + 8 + 8 + 8 + 4;
// The summary is read whole: a 10 GB file's is a few hundred kilobytes.
constexpr uint64_t kMaxSummary = uint64_t{64} << 20;

std::string_view string_field(ByteCursor& c) {
  const uint32_t n = c.u32();
  return c.bytes(n);
}

struct Channel {
  std::string topic, encoding;
  uint16_t schema = 0;
};

class McapReader final : public MessageReader {
 public:
  explicit McapReader(InputFile file) : file_(std::move(file)) {}

  Status open() {
    std::string magic;
    LIDARQ_TRY(file_.read_at(0, kMcapMagic.size(), magic));
    if (magic != kMcapMagic) return fail(Errc::parse, "not an MCAP file (no MCAP magic)");
    summary_ = read_summary();
    if (!summary_) {
      schemas_.clear();
      channels_.clear();
      stats_.clear();
      chunk_channels_.clear();
      chunk_message_indexes_.clear();
      chunk_offsets_.clear();
      scan();
    }
    return {};
  }

  std::string kind() const override { return "mcap"; }

  Result<std::vector<BagTopic>> topics() override {
    std::map<uint16_t, TopicDef> defs;
    for (const auto& [id, c] : channels_) {
      auto schema = schemas_.find(c.schema);
      defs[id] = TopicDef{c.topic, schema != schemas_.end() ? schema->second : "",
                          c.encoding == "ros1" ? MessageEncoding::ros1 : MessageEncoding::cdr};
    }
    return merge_topics(defs, stats_);
  }

  Status select(const BagTopic& topic) override {
    selected_.clear();
    for (const auto& [id, c] : channels_) {
      if (c.topic != topic.name) continue;
      if (c.encoding != "cdr" && c.encoding != "ros1")
        return fail(Errc::unsupported,
                    fmt::format("topic {} has message encoding '{}' (lidarq reads cdr and ros1)",
                                quote_bytes(topic.name), quote_bytes(c.encoding)));
      selected_.insert(id);
    }
    topic_ = topic.name;
    pos_ = kMcapMagic.size();
    chunk_ = {};
    chunk_off_ = 0;
    return {};
  }

  Result<std::optional<BagMessage>> next() override {
    fatal_ = false;
    while (true) {
      if (chunk_off_ < chunk_.size()) {
        auto msg = next_record_in(chunk_, chunk_off_);
        if (!msg) {
          chunk_ = {};
          chunk_off_ = 0;
          return msg.error();
        }
        if (*msg) return msg;
        continue;
      }
      if (done_reading_ || pos_ >= file_.size()) return std::optional<BagMessage>();
      const uint64_t at = pos_;
      uint8_t op = 0;
      uint64_t len = 0;
      if (auto st = record_head(at, op, len); !st) return fatal_error(st.error(), at);
      const uint64_t content = at + 9;
      pos_ = content + len;
      if (op == kDataEnd || op == kFooter) {
        done_reading_ = true;
        return std::optional<BagMessage>();
      }
      if (op == kMessage) {
        if (len < 22) return fatal_error(fail(Errc::parse, "message record shorter than 22 bytes"), at);
        if (auto st = file_.read_at(content, 2, record_); !st) return fatal_error(st.error(), at);
        if (!selected_.count(ByteCursor(record_).u16())) continue;
        if (auto st = file_.read_at(content, len, record_); !st) return fatal_error(st.error(), at);
        std::size_t off = 0;
        return message_of(record_, off, len);
      }
      if (op == kSchema || op == kChannel) {
        if (auto st = file_.read_at(content, len, record_); !st) return fatal_error(st.error(), at);
        ByteCursor c(record_);
        define(op, c);
        continue;
      }
      if (op == kChunk) {
        if (summary_ && !chunk_may_hold(chunk_channels_, at, selected_)) continue;
        if (len > kMaxChunkBytes)
          return fail(Errc::parse, fmt::format("chunk at byte {} claims {} bytes", at, len));
        // Read and decompressed on the prefetch thread while the previous chunk was decoded,
        // where the summary says which chunk comes next.
        auto got = prefetch_.take(at);
        chunk_off_ = 0;
        chunk_ = got ? *got : std::string_view();
        if (!got)
          return fail(got.error().code, fmt::format("chunk at byte {}: {}", at, got.error().message));
      }
    }
  }

  Result<int64_t> skip(int64_t n) override {
    // Between chunks, with a summary: a chunk is passed unread, by its message indexes' counts.
    return skip_chunks(
        n,
        [&]() -> std::optional<int64_t> {
          if (!summary_ || chunk_off_ < chunk_.size() || done_reading_) return std::nullopt;
          pass_to_messages();
          if (pos_ >= file_.size()) return std::nullopt;
          return selected_in_chunk(pos_);
        },
        [&]() -> Status {
          uint8_t op = 0;
          uint64_t len = 0;
          if (auto st = record_head(pos_, op, len); !st) return fatal_error(st.error(), pos_);
          pos_ += 9 + len;
          return {};
        });
  }

  bool fatal() const override { return fatal_; }
  uint64_t position() const override { return pos_; }

  std::string summary_members() override {
    std::string compression;
    for (const auto& c : compressions_)
      compression += (compression.empty() ? "" : ", ") + json_string(c);
    // A summary that fails its CRC is not trusted: the counts come from a scan, and info says so.
    return fmt::format(R"("summary": {}, {}"chunks": {}, "compression": [{}], "bytes": {})",
                       summary_ ? "true" : "false",
                       summary_crc_failed_ ? R"("summary_crc_mismatch": true, )" : "", chunk_count_,
                       compression, file_.size());
  }

 private:
  Status record_head(uint64_t at, uint8_t& op, uint64_t& len) {
    LIDARQ_TRY(file_.read_at(at, 9, head_));
    ByteCursor c(head_);
    op = c.u8();
    len = c.u64();
    if (len > file_.size() - at - 9)
      return fail(Errc::parse, fmt::format("truncated: the record at byte {} ({} bytes) ends past "
                                           "the end of the file ({} bytes)", at, len, file_.size()));
    return {};
  }

  /// With a summary (which defines every schema and channel): moves past the records that
  /// hold no message (header, definitions, message indexes, attachments, ...) to the next chunk,
  /// message or end of the data.
  void pass_to_messages() {
    uint8_t op = 0;
    uint64_t len = 0;
    while (pos_ < file_.size() && record_head(pos_, op, len) && op != kMessage && op != kChunk &&
           op != kDataEnd && op != kFooter)
      pos_ += 9 + len;
  }

  /// The messages of the selected channels in the chunk at `offset`: each channel's message
  /// index (after the chunk) holds 16 bytes per message. nullopt when the summary does not
  /// index the chunk or an index cannot be read.
  std::optional<int64_t> selected_in_chunk(uint64_t offset) {
    auto it = chunk_message_indexes_.find(offset);
    if (it == chunk_message_indexes_.end()) return std::nullopt;
    int64_t k = 0;
    for (const auto& [ch, at] : it->second) {
      if (!selected_.count(ch)) continue;
      if (!file_.read_at(at, 9 + 2 + 4, head_)) return std::nullopt;
      ByteCursor c(head_);
      const uint8_t op = c.u8();
      c.u64();  // record length
      const uint16_t channel = c.u16();
      const uint32_t bytes = c.u32();
      if (op != kMessageIndex || channel != ch) return std::nullopt;
      k += bytes / 16;
    }
    return k;
  }

  Error fatal_error(const Error& e, uint64_t at) {
    fatal_ = true;
    pos_ = at;
    done_reading_ = true;
    return fail(e.code, fmt::format("record at byte {}: {}", at, e.message));
  }

  /// Records a schema or channel definition.
  void define(uint8_t op, ByteCursor& c) {
    if (op == kSchema) {
      const uint16_t id = c.u16();
      std::string_view name = string_field(c);
      if (c.ok() && id != 0) schemas_[id] = std::string(name);
    } else {
      Channel ch;
      const uint16_t id = c.u16();
      ch.schema = c.u16();
      ch.topic = std::string(string_field(c));
      ch.encoding = std::string(string_field(c));
      if (!c.ok()) return;
      if (!topic_.empty() && ch.topic == topic_ && (ch.encoding == "cdr" || ch.encoding == "ros1"))
        selected_.insert(id);
      channels_[id] = std::move(ch);
    }
  }

  /// A message record's content (at `off` in `bytes`, `len` long) if its channel is selected.
  Result<std::optional<BagMessage>> message_of(std::string_view bytes, std::size_t off, uint64_t len) {
    ByteCursor c(bytes.substr(off, len));
    const uint16_t channel = c.u16();
    c.u32();  // sequence
    const uint64_t log_time = c.u64();
    c.u64();  // publish_time
    if (!c.ok()) return fail(Errc::parse, "message record shorter than 22 bytes");
    if (!selected_.count(channel)) return std::optional<BagMessage>();
    return std::optional<BagMessage>(BagMessage{static_cast<int64_t>(log_time), c.rest()});
  }

  /// The next record of a decompressed chunk: a message of the topic, or nothing.
  Result<std::optional<BagMessage>> next_record_in(std::string_view bytes, std::size_t& off) {
    ByteCursor c(bytes.substr(off));
    const uint8_t op = c.u8();
    const uint64_t len = c.u64();
    if (!c.ok() || len > c.left())
      return fail(Errc::parse, "a record inside a chunk passes the chunk's end");
    const std::size_t content = off + 9;
    off = content + len;
    if (op == kMessage) return message_of(bytes, content, len);
    if (op == kSchema || op == kChannel) {
      ByteCursor d(bytes.substr(content, len));
      define(op, d);
    }
    return std::optional<BagMessage>();
  }

  /// A chunk record's content checked and decompressed by `d`: its records. `method` gets its
  /// compression once the fields are read. Touches no member: the prefetch thread runs it too.
  static Result<std::string_view> decode_chunk(std::string_view content, Decompressor& d,
                                               std::optional<std::string>* method = nullptr) {
    ByteCursor c(content);
    c.u64();  // message_start_time
    c.u64();  // message_end_time
    const uint64_t size = c.u64();
    const uint32_t crc = c.u32();
    const std::string_view compression = string_field(c);
    const uint64_t n = c.u64();
    std::string_view records = c.bytes(n);
    if (!c.ok()) return fail(Errc::parse, "chunk record shorter than its fields say");
    if (method) *method = std::string(compression);
    auto got = d.decompress(compression, records, size);
    if (!got) return got.error();
    if (crc != 0) {
      if (const uint32_t have = crc32(*got); have != crc)
        return fail(Errc::parse, fmt::format("CRC {:08x} of the uncompressed records is not the "
                                             "chunk's {:08x}", have, crc));
    }
    return got;
  }

  /// Checks and decompresses a chunk record's content into chunk_ (the scan without a summary).
  Status load_chunk(std::string_view content) {
    std::optional<std::string> method;
    auto got = decode_chunk(content, decompressor_, &method);
    if (method) compressions_.insert(method->empty() ? "none" : *method);
    chunk_off_ = 0;
    chunk_ = got ? *got : std::string_view();
    return got ? Status{} : Status(got.error());
  }

  /// Reads the chunk record at `at` into `raw` and decodes it (ChunkPrefetch's load: reads the
  /// file only).
  Result<std::string_view> load_chunk_at(uint64_t at, ByteBuffer& raw, Decompressor& d) const {
    LIDARQ_TRY(file_.read_at(at, 9, raw));
    ByteCursor c(raw);
    const uint8_t op = c.u8();
    const uint64_t len = c.u64();
    if (op != kChunk || len > kMaxChunkBytes || len > file_.size() - at - 9)
      return fail(Errc::parse, "not a chunk record that fits in the file");
    LIDARQ_TRY(file_.read_at(at + 9, len, raw));
    return decode_chunk(raw, d);
  }

  /// The next chunk after the one at `at` that may hold the topic, by the summary's chunk
  /// indexes: what the prefetch thread loads while this one is read.
  std::optional<uint64_t> next_chunk_after(uint64_t at) const {
    if (!summary_) return std::nullopt;
    for (auto it = chunk_offsets_.upper_bound(at); it != chunk_offsets_.end(); ++it)
      if (chunk_may_hold(chunk_channels_, *it, selected_)) return *it;
    return std::nullopt;
  }

  /// Reads the footer and summary section; false when there is none, it does not pass its CRC
  /// or it has no statistics (then the data section is scanned).
  bool read_summary() {
    const uint64_t size = file_.size();
    if (size < 2 * kMcapMagic.size() + kFooterRecord) return false;
    const uint64_t footer = size - kMcapMagic.size() - kFooterRecord;
    std::string bytes;
    if (!file_.read_at(footer, kFooterRecord + kMcapMagic.size(), bytes)) return false;
    ByteCursor f(bytes);
    if (f.u8() != kFooter || f.u64() != 20) return false;
    const uint64_t start = f.u64();
    f.u64();  // summary_offset_start
    const uint32_t crc = f.u32();
    if (bytes.substr(kFooterRecord) != kMcapMagic) return false;
    if (start == 0 || start < kMcapMagic.size() || start > footer || footer - start > kMaxSummary)
      return false;
    std::string summary;
    if (!file_.read_at(start, footer - start, summary)) return false;
    if (crc != 0 && crc32(std::string_view(bytes).substr(0, 1 + 8 + 8 + 8), crc32(summary)) != crc) {
      summary_crc_failed_ = true;
      return false;
    }
    bool have_stats = false;
    ByteCursor c(summary);
    while (c.left() > 0) {
      const uint8_t op = c.u8();
      const uint64_t len = c.u64();
      if (!c.ok() || len > c.left()) return false;
      ByteCursor r(c.bytes(len));
      if (op == kSchema || op == kChannel) define(op, r);
      if (op == kStatistics) have_stats = read_statistics(r);
      if (op == kChunkIndex && !read_chunk_index(r)) return false;
    }
    return have_stats;
  }

  bool read_statistics(ByteCursor& r) {
    r.u64();  // message_count
    r.u16();  // schema_count
    r.u32();  // channel_count
    r.u32();  // attachment_count
    r.u32();  // metadata_count
    chunk_count_ = r.u32();
    const auto t0 = static_cast<int64_t>(r.u64());
    const auto t1 = static_cast<int64_t>(r.u64());
    const uint32_t n = r.u32();
    ByteCursor m(r.bytes(n));
    while (r.ok() && m.left() > 0) {
      const uint16_t ch = m.u16();
      const uint64_t count = m.u64();
      if (!m.ok()) return false;
      stats_[ch].messages += static_cast<int64_t>(count);
    }
    // Per topic, the time range of the chunks that hold it (chunk indexes); else the file's.
    for (auto& [ch, s] : stats_) {
      if (!s.start) s.start = t0;
      if (!s.end) s.end = t1;
    }
    return r.ok();
  }

  bool read_chunk_index(ByteCursor& r) {
    const auto t0 = static_cast<int64_t>(r.u64());
    const auto t1 = static_cast<int64_t>(r.u64());
    const uint64_t offset = r.u64();
    r.u64();  // chunk_length
    const uint32_t n = r.u32();
    ByteCursor m(r.bytes(n));
    r.u64();  // message_index_length
    const std::string_view method = string_field(r);
    if (!r.ok()) return false;
    compressions_.insert(method.empty() ? "none" : std::string(method));
    chunk_offsets_.insert(offset);
    // Message indexes are optional: a chunk without them is not known to lack any channel.
    if (m.left() == 0) return true;
    auto& channels = chunk_channels_[offset];
    auto& indexes = chunk_message_indexes_[offset];
    while (m.left() > 0) {
      const uint16_t ch = m.u16();
      const uint64_t at = m.u64();
      if (!m.ok()) return false;
      channels.insert(ch);
      indexes[ch] = at;
      stats_[ch].widen(t0, t1);
    }
    return true;
  }

  /// Without a usable summary: every record, chunks decompressed, for definitions and counts.
  /// A cut or corrupt tail ends the scan; reading the messages reports it.
  void scan() {
    uint64_t pos = kMcapMagic.size();
    while (pos < file_.size()) {
      uint8_t op = 0;
      uint64_t len = 0;
      if (!record_head(pos, op, len)) return;
      const uint64_t content = pos + 9;
      pos = content + len;
      if (op == kDataEnd || op == kFooter) return;
      if (op != kSchema && op != kChannel && op != kMessage && op != kChunk) continue;
      if (op == kChunk && len > kMaxChunkBytes) continue;
      // Of a message only its channel and times: its data may be gigabytes.
      const uint64_t need = op == kMessage ? std::min<uint64_t>(len, 22) : len;
      if (!file_.read_at(content, need, record_)) return;
      if (op == kChunk) {
        ++chunk_count_;
        if (!load_chunk(record_)) continue;
        std::size_t off = 0;
        while (off < chunk_.size()) {
          ByteCursor c(chunk_.substr(off));
          const uint8_t iop = c.u8();
          const uint64_t ilen = c.u64();
          if (!c.ok() || ilen > c.left()) break;
          ByteCursor d(chunk_.substr(off + 9, ilen));
          off += 9 + ilen;
          count_or_define(iop, d);
        }
        chunk_ = {};
        chunk_off_ = 0;
      } else {
        ByteCursor d(record_);
        count_or_define(op, d);
      }
    }
  }

  void count_or_define(uint8_t op, ByteCursor& d) {
    if (op == kSchema || op == kChannel) define(op, d);
    if (op != kMessage) return;
    const uint16_t ch = d.u16();
    d.u32();
    const auto t = static_cast<int64_t>(d.u64());
    if (d.ok()) stats_[ch].add(1, t, t);
  }

  InputFile file_;
  bool summary_ = false;
  bool summary_crc_failed_ = false;
  std::map<uint16_t, std::string> schemas_;
  std::map<uint16_t, Channel> channels_;
  std::map<uint16_t, MessageStats> stats_;
  std::map<uint64_t, std::set<uint16_t>> chunk_channels_;
  std::map<uint64_t, std::map<uint16_t, uint64_t>> chunk_message_indexes_;  // chunk -> channel -> at
  std::set<uint64_t> chunk_offsets_;  // every chunk of the summary
  std::set<std::string> compressions_;
  int64_t chunk_count_ = 0;

  std::string topic_;
  std::set<uint16_t> selected_;
  uint64_t pos_ = 0;
  bool done_reading_ = false;
  bool fatal_ = false;
  std::string head_;
  ByteBuffer record_;
  std::string_view chunk_;  // in record_ (uncompressed), or decompressor_'s buffer
  Decompressor decompressor_;
  std::size_t chunk_off_ = 0;
  // Last: its thread stops before the file it reads closes.
  ChunkPrefetch prefetch_{
      [this](uint64_t at, ByteBuffer& raw, Decompressor& d) { return load_chunk_at(at, raw, d); },
      [this](uint64_t at) { return next_chunk_after(at); }};
};

}  // namespace

Result<std::unique_ptr<MessageReader>> open_mcap(const std::string& path) {
  auto file = InputFile::open(path);
  if (!file) return file.error();
  auto reader = std::make_unique<McapReader>(std::move(file).value());
  LIDARQ_TRY(reader->open());
  return std::unique_ptr<MessageReader>(std::move(reader));
}

}  // namespace lidarq::ros
