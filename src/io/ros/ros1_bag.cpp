// The ROS 1 bag reader. Records are `uint32 header_len, header, uint32 data_len, data`; a
// header is a list of `uint32 len, name=value` fields, `op` saying which record it is.

#include "io/ros/ros1_bag.hpp"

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

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
constexpr uint32_t kMaxHeader = 1u << 20;  // headers are a few hundred bytes

enum Op : uint8_t {
  kMessage = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07
};

/// The name=value fields of a record header: a view of its bytes, checked once, each field
/// looked up by a walk over them (a header holds a handful), so parsing one allocates nothing.
class HeaderFields {
 public:
  static Result<HeaderFields> parse(std::string_view bytes) {
    HeaderFields h;
    h.bytes_ = bytes;
    ByteCursor c(bytes);
    while (c.left() > 0) {
      const uint32_t n = c.u32();
      std::string_view field = c.bytes(n);
      if (!c.ok()) return fail(Errc::parse, "record header field passes the header's end");
      if (field.find('=') == std::string_view::npos)
        return fail(Errc::parse, "record header field without '='");
    }
    return h;
  }
  /// The first field called `name`.
  std::optional<std::string_view> get(std::string_view name) const {
    ByteCursor c(bytes_);
    while (c.left() > 0) {
      std::string_view field = c.bytes(c.u32());
      const auto eq = field.find('=');
      if (field.substr(0, eq) == name) return field.substr(eq + 1);
    }
    return std::nullopt;
  }
  template <class T>
  std::optional<T> number(std::string_view name) const {
    auto v = get(name);
    if (!v || v->size() != sizeof(T)) return std::nullopt;
    ByteCursor c(*v);
    if constexpr (sizeof(T) == 1) return static_cast<T>(c.u8());
    if constexpr (sizeof(T) == 4) return static_cast<T>(c.u32());
    if constexpr (sizeof(T) == 8) return static_cast<T>(c.u64());
  }
  std::optional<uint8_t> op() const { return number<uint8_t>("op"); }

 private:
  std::string_view bytes_;  // checked by parse: every field is inside and has a '='
};

/// A ROS time field (uint32 sec, uint32 nsec) in nanoseconds.
int64_t ros_time_ns(uint64_t packed) {
  return static_cast<int64_t>(packed & 0xffffffffu) * 1000000000LL +
         static_cast<int64_t>(packed >> 32);
}

class Ros1Reader final : public MessageReader {
 public:
  explicit Ros1Reader(InputFile file) : file_(std::move(file)) {}

  Status open() {
    std::string magic;
    LIDARQ_TRY(file_.read_at(0, kMagic.size(), magic));
    if (magic != kMagic) return fail(Errc::parse, "not a ROS 1 bag (no \"#ROSBAG V2.0\" line)");
    Record head;
    LIDARQ_TRY(read_top(kMagic.size(), head));
    auto h = HeaderFields::parse(head.header);
    if (!h) return h.error();
    if (h->op() != kBagHeader) return fail(Errc::parse, "the first record is not a bag header");
    data_start_ = head.end;
    const uint64_t index_pos = h->number<uint64_t>("index_pos").value_or(0);
    if (index_pos >= data_start_ && index_pos < file_.size()) indexed_ = read_index(index_pos);
    data_end_ = indexed_ ? index_pos : file_.size();
    if (!indexed_) {
      conns_.clear();
      stats_.clear();
      scan();
    }
    return {};
  }

  std::string kind() const override { return "ros1-bag"; }

  Result<std::vector<BagTopic>> topics() override { return merge_topics(conns_, stats_); }

  Status select(const BagTopic& topic) override {
    selected_.clear();
    for (const auto& [id, c] : conns_)
      if (c.topic == topic.name) selected_.insert(id);
    topic_ = topic.name;
    pos_ = data_start_;
    chunk_ = {};
    chunk_off_ = 0;
    fatal_ = false;
    return {};
  }

  Result<std::optional<BagMessage>> next() override {
    fatal_ = false;
    while (true) {
      if (chunk_off_ < chunk_.size()) {
        auto msg = next_in_chunk();
        if (!msg) return msg.error();
        if (*msg) return msg;
        continue;
      }
      if (pos_ >= data_end_) return std::optional<BagMessage>();
      Record r;
      if (auto st = read_top(pos_, r); !st) {
        fatal_ = true;
        return st.error();
      }
      const uint64_t at = pos_;
      pos_ = r.end;
      auto h = HeaderFields::parse(r.header);
      if (!h) return fatal_error(h.error(), at);
      const auto op = h->op();
      if (op == kConnection) {
        add_connection(*h, r, at);
      } else if (op == kChunk) {
        if (indexed_ && !chunk_may_hold(chunk_conns_, at, selected_)) continue;
        // Read and decompressed on the prefetch thread while the previous chunk was decoded,
        // where the index says which chunk comes next.
        auto got = prefetch_.take(at);
        chunk_off_ = 0;
        chunk_ = got ? *got : std::string_view();
        if (!got)  // this chunk is lost; the next one is read
          return fail(got.error().code, fmt::format("chunk at byte {}: {}", at, got.error().message));
      } else if (op == kMessage) {
        auto conn = h->number<uint32_t>("conn");
        if (!conn || !selected_.count(*conn)) continue;
        if (auto st = file_.read_at(r.data_pos, r.data_len, message_); !st) {
          return fatal_error(st.error(), at);
        }
        return std::optional<BagMessage>(
            BagMessage{ros_time_ns(h->number<uint64_t>("time").value_or(0)), message_});
      }
    }
  }

  Result<int64_t> skip(int64_t n) override {
    // Between chunks, with the index: a chunk is passed unread, by its count.
    return skip_chunks(
        n,
        [&]() -> std::optional<int64_t> {
          if (!indexed_ || chunk_off_ < chunk_.size()) return std::nullopt;
          pass_to_messages();
          if (pos_ >= data_end_) return std::nullopt;
          return selected_in_chunk(pos_);
        },
        [&]() -> Status {
          Record r;
          if (auto st = read_top(pos_, r); !st) return fatal_error(st.error(), pos_);
          pos_ = r.end;
          return {};
        });
  }

  bool fatal() const override { return fatal_; }
  uint64_t position() const override { return pos_; }

  std::string summary_members() override {
    std::string compression;
    for (const auto& c : compressions_) compression += (compression.empty() ? "" : ", ") + json_string(c);
    return fmt::format(R"("indexed": {}, "chunks": {}, "compression": [{}], "bytes": {})",
                       indexed_ ? "true" : "false", chunk_count_, compression, file_.size());
  }

 private:
  /// A record's header bytes (in the buffer read_top was given) and where its data is.
  struct Record {
    std::string_view header;
    uint64_t data_pos = 0;
    uint32_t data_len = 0;
    uint64_t end = 0;
  };

  /// The top-level record at `pos`, its header read into header_ (valid until the next read).
  Status read_top(uint64_t pos, Record& r) { return read_top(pos, r, header_); }
  /// The same with the header in `buf` (touches no member: the prefetch threads call it).
  Status read_top(uint64_t pos, Record& r, ByteBuffer& buf) const {
    std::string len;
    LIDARQ_TRY(file_.read_at(pos, 4, len));
    const uint32_t header_len = ByteCursor(len).u32();
    if (header_len > kMaxHeader)
      return fail(Errc::parse, fmt::format("record at byte {} has a {}-byte header", pos, header_len));
    LIDARQ_TRY(file_.read_at(pos + 4, header_len, buf));
    r.header = buf.view();
    LIDARQ_TRY(file_.read_at(pos + 4 + header_len, 4, len));
    r.data_len = ByteCursor(len).u32();
    r.data_pos = pos + 8 + header_len;
    r.end = r.data_pos + r.data_len;
    if (r.end > file_.size())
      return fail(Errc::parse, fmt::format("truncated: the record at byte {} ends past the end "
                                           "of the file ({} bytes)", pos, file_.size()));
    return {};
  }

  /// With the index (which lists every connection): moves past the index data and connection
  /// records, to the next chunk or message.
  void pass_to_messages() {
    Record r;
    while (pos_ < data_end_ && read_top(pos_, r)) {
      auto h = HeaderFields::parse(r.header);
      if (!h || (h->op() != kIndexData && h->op() != kConnection)) return;
      pos_ = r.end;
    }
  }

  /// The messages of the selected topic in the chunk at `offset`, by the index.
  std::optional<int64_t> selected_in_chunk(uint64_t offset) const {
    auto it = chunk_counts_.find(offset);
    if (it == chunk_counts_.end()) return std::nullopt;
    int64_t k = 0;
    for (const auto& [conn, count] : it->second)
      if (selected_.count(conn)) k += count;
    return k;
  }

  Error fatal_error(const Error& e, uint64_t at) {
    fatal_ = true;
    pos_ = at;
    return fail(e.code, fmt::format("record at byte {}: {}", at, e.message));
  }

  void add_connection(const HeaderFields& h, const Record& r, uint64_t at) {
    std::string data;
    if (!file_.read_at(r.data_pos, r.data_len, data)) return;
    add_connection(h, data);
    (void)at;
  }
  void add_connection(const HeaderFields& h, std::string_view data) {
    auto conn = h.number<uint32_t>("conn");
    auto topic = h.get("topic");
    auto fields = HeaderFields::parse(data);
    if (!conn || !topic || !fields) return;
    auto type = fields->get("type");
    auto& c = conns_[*conn];
    c.topic = std::string(*topic);
    c.type = type ? std::string(*type) : "";
    c.encoding = MessageEncoding::ros1;
    if (!topic_.empty() && c.topic == topic_) selected_.insert(*conn);
  }

  /// Reads the connections and chunk infos after index_pos; false if they are not readable.
  bool read_index(uint64_t pos) {
    while (pos < file_.size()) {
      Record r;
      if (!read_top(pos, r)) return false;
      auto h = HeaderFields::parse(r.header);
      if (!h) return false;
      std::string data;
      if (!file_.read_at(r.data_pos, r.data_len, data)) return false;
      if (h->op() == kConnection) {
        add_connection(*h, data);
      } else if (h->op() == kChunkInfo) {
        const auto chunk_pos = h->number<uint64_t>("chunk_pos");
        const auto t0 = ros_time_ns(h->number<uint64_t>("start_time").value_or(0));
        const auto t1 = ros_time_ns(h->number<uint64_t>("end_time").value_or(0));
        const auto count = h->number<uint32_t>("count").value_or(0);
        if (!chunk_pos) return false;
        ByteCursor c(data);
        auto& conns = chunk_conns_[*chunk_pos];
        for (uint32_t i = 0; i < count && c.ok(); ++i) {
          const uint32_t conn = c.u32();
          const uint32_t n = c.u32();
          if (!c.ok()) return false;
          conns.insert(conn);
          chunk_counts_[*chunk_pos][conn] += n;
          stats_[conn].add(n, t0, t1);
        }
        ++chunk_count_;
      }
      pos = r.end;
    }
    // The compression of each chunk is in the chunk's own header: read the first one's.
    if (!chunk_conns_.empty()) {
      Record r;
      if (read_top(chunk_conns_.begin()->first, r)) {
        if (auto h = HeaderFields::parse(r.header); h && h->get("compression"))
          compressions_.insert(std::string(*h->get("compression")));
      }
    }
    return true;
  }

  /// Without an index: every record, chunks decompressed, for the connections and counts. A
  /// cut or corrupt tail ends the scan; reading the messages reports it.
  void scan() {
    uint64_t pos = data_start_;
    while (pos < data_end_) {
      Record r;
      if (!read_top(pos, r)) return;
      auto h = HeaderFields::parse(r.header);
      if (!h) return;
      pos = r.end;
      if (h->op() == kConnection) {
        add_connection(*h, r, pos);
      } else if (h->op() == kMessage) {
        count_message(*h);
      } else if (h->op() == kChunk) {
        ++chunk_count_;
        if (!load_chunk(*h, r, pos)) continue;
        while (chunk_off_ < chunk_.size()) {
          auto inner = inner_record();
          if (!inner) break;
          const auto op = inner->first.op();
          if (op == kConnection) add_connection(inner->first, inner->second);
          if (op == kMessage) count_message(inner->first);
        }
        chunk_ = {};
        chunk_off_ = 0;
      }
    }
  }

  void count_message(const HeaderFields& h) {
    auto conn = h.number<uint32_t>("conn");
    if (!conn) return;
    const int64_t t = ros_time_ns(h.number<uint64_t>("time").value_or(0));
    stats_[*conn].add(1, t, t);
  }

  Status load_chunk(const HeaderFields& h, const Record& r, uint64_t at) {
    chunk_ = {};
    chunk_off_ = 0;
    const std::string method(h.get("compression").value_or("none"));
    compressions_.insert(method);
    const auto size = h.number<uint32_t>("size");
    Status st = size ? file_.read_at(r.data_pos, r.data_len, compressed_)
                     : fail(Errc::parse, "chunk header has no size");
    if (st) {
      auto got = decompressor_.decompress(method, compressed_, size.value_or(0));
      if (got) chunk_ = *got;
      else st = got.error();
    }
    if (!st) {
      chunk_ = {};
      return fail(st.error().code, fmt::format("chunk at byte {}: {}", at, st.error().message));
    }
    return {};
  }

  /// Reads the chunk record at `at` into `raw` and decompresses it with `d` (ChunkPrefetch's
  /// load: reads the file only).
  Result<std::string_view> load_chunk_at(uint64_t at, ByteBuffer& raw, Decompressor& d) const {
    // The header is read into `raw` too, the chunk's data then over it: what is kept of the
    // header is copied first (a compression's name is short: no allocation).
    Record r;
    LIDARQ_TRY(read_top(at, r, raw));
    auto h = HeaderFields::parse(r.header);
    if (!h) return h.error();
    if (h->op() != kChunk) return fail(Errc::parse, "not a chunk record");
    const auto size = h->number<uint32_t>("size");
    if (!size) return fail(Errc::parse, "chunk header has no size");
    const std::string method(h->get("compression").value_or("none"));
    LIDARQ_TRY(file_.read_at(r.data_pos, r.data_len, raw));
    return d.decompress(method, raw, *size);
  }

  /// The next chunk after the one at `at` that may hold the topic, by the index: what the
  /// prefetch thread loads while this one is read.
  std::optional<uint64_t> next_chunk_after(uint64_t at) const {
    if (!indexed_) return std::nullopt;
    for (auto it = chunk_conns_.upper_bound(at); it != chunk_conns_.end(); ++it)
      if (chunk_may_hold(chunk_conns_, it->first, selected_)) return it->first;
    return std::nullopt;
  }

  /// The next record inside the chunk: its header and its data.
  Result<std::pair<HeaderFields, std::string_view>> inner_record() {
    ByteCursor c(chunk_.substr(chunk_off_));
    const uint32_t hl = c.u32();
    std::string_view header = c.bytes(hl);
    const uint32_t dl = c.u32();
    std::string_view data = c.bytes(dl);
    if (!c.ok()) {
      chunk_off_ = chunk_.size();
      return fail(Errc::parse, "a record inside a chunk passes the chunk's end");
    }
    chunk_off_ += c.pos();
    auto h = HeaderFields::parse(header);
    if (!h) {
      chunk_off_ = chunk_.size();
      return h.error();
    }
    return std::make_pair(std::move(h).value(), data);
  }

  Result<std::optional<BagMessage>> next_in_chunk() {
    auto inner = inner_record();
    if (!inner) {
      chunk_ = {};
      chunk_off_ = 0;
      return fail(Errc::parse, fmt::format("chunk before byte {}: {}", pos_, inner.error().message));
    }
    const auto op = inner->first.op();
    if (op == kConnection) add_connection(inner->first, inner->second);
    if (op != kMessage) return std::optional<BagMessage>();
    auto conn = inner->first.number<uint32_t>("conn");
    if (!conn || !selected_.count(*conn)) return std::optional<BagMessage>();
    return std::optional<BagMessage>(
        BagMessage{ros_time_ns(inner->first.number<uint64_t>("time").value_or(0)), inner->second});
  }

  InputFile file_;
  uint64_t data_start_ = 0, data_end_ = 0;
  bool indexed_ = false;
  std::map<uint32_t, TopicDef> conns_;
  std::map<uint32_t, MessageStats> stats_;
  std::map<uint64_t, std::set<uint32_t>> chunk_conns_;
  std::map<uint64_t, std::map<uint32_t, int64_t>> chunk_counts_;  // chunk -> conn -> messages
  std::set<std::string> compressions_;
  int64_t chunk_count_ = 0;

  std::string topic_;
  std::set<uint32_t> selected_;
  uint64_t pos_ = 0;
  ByteBuffer header_, compressed_, message_;  // header_: the last top-level record's (read_top)
  std::string_view chunk_;  // compressed_ itself, or decompressor_'s buffer
  Decompressor decompressor_;
  std::size_t chunk_off_ = 0;
  bool fatal_ = false;
  // Last: its thread stops before the file it reads closes.
  ChunkPrefetch prefetch_{
      [this](uint64_t at, ByteBuffer& raw, Decompressor& d) { return load_chunk_at(at, raw, d); },
      [this](uint64_t at) { return next_chunk_after(at); }};
};

}  // namespace

bool is_ros1_bag(std::string_view head) { return head.substr(0, kMagic.size()) == kMagic; }

Result<std::unique_ptr<MessageReader>> open_ros1_bag(const std::string& path) {
  auto file = InputFile::open(path);
  if (!file) return file.error();
  auto reader = std::make_unique<Ros1Reader>(std::move(file).value());
  LIDARQ_TRY(reader->open());
  return std::unique_ptr<MessageReader>(std::move(reader));
}

}  // namespace lidarq::ros
