// The test writers of ROS recordings (ros_writers.hpp).

#include "support/ros_writers.hpp"

#include <lz4frame.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <zlib.h>
#include <zstd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include <fmt/format.h>

namespace lidarq::test {

namespace {

template <class T>
void put(std::string& out, T v) {
  char b[sizeof v];
  std::memcpy(b, &v, sizeof v);
  out.append(b, sizeof v);
}

void put_string(std::string& out, std::string_view s) {
  put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out.append(s);
}

/// CDR: values aligned to their size, counted from after the encapsulation header.
struct Cdr {
  std::string out{"\x00\x01\x00\x00", 4};
  void align(std::size_t n) {
    while ((out.size() - 4) % n != 0) out.push_back('\0');
  }
  template <class T>
  void value(T v) {
    align(sizeof v);
    put(out, v);
  }
  void string(std::string_view s) {
    value<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    out.append(s);
    out.push_back('\0');
  }
};

uint32_t crc(std::string_view b) {
  return static_cast<uint32_t>(::crc32(0, reinterpret_cast<const Bytef*>(b.data()),
                                       static_cast<uInt>(b.size())));
}

std::string record(uint8_t op, std::string_view content) {
  std::string r;
  put<uint8_t>(r, op);
  put<uint64_t>(r, content.size());
  r.append(content);
  return r;
}

std::string compress(const std::string& method, const std::string& in) {
  if (method == "zstd") {
    std::string out(ZSTD_compressBound(in.size()), '\0');
    out.resize(ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 1));
    return out;
  }
  if (method == "lz4") {
    std::string out(LZ4F_compressFrameBound(in.size(), nullptr), '\0');
    out.resize(LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr));
    return out;
  }
  return in;
}

}  // namespace

Cloud2 cloud2_of(const PointCloud& cloud, int32_t sec, uint32_t nsec) {
  Cloud2 m;
  m.sec = sec;
  m.nsec = nsec;
  m.width = static_cast<uint32_t>(cloud.size());
  m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"intensity", 12, 7, 1}};
  m.point_step = 16;
  if (cloud.has_ring()) {
    m.fields.push_back({"ring", 16, 4, 1});
    m.point_step = 18;
  }
  m.row_step = m.point_step * m.width;
  m.data.reserve(m.row_step);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    put(m.data, cloud.x[i]);
    put(m.data, cloud.y[i]);
    put(m.data, cloud.z[i]);
    put(m.data, cloud.intensity[i]);
    if (cloud.has_ring()) put(m.data, cloud.ring[i]);
  }
  return m;
}

std::string serialize_ros1(const Cloud2& m) {
  std::string out;
  put<uint32_t>(out, 0);  // seq
  put<uint32_t>(out, static_cast<uint32_t>(m.sec));
  put<uint32_t>(out, m.nsec);
  put_string(out, m.frame_id);
  put(out, m.height);
  put(out, m.width);
  put<uint32_t>(out, static_cast<uint32_t>(m.fields.size()));
  for (const auto& f : m.fields) {
    put_string(out, f.name);
    put(out, f.offset);
    put(out, f.datatype);
    put(out, f.count);
  }
  put<uint8_t>(out, m.is_bigendian);
  put(out, m.point_step);
  put(out, m.row_step);
  put_string(out, m.data);
  put<uint8_t>(out, m.is_dense);
  return out;
}

std::string serialize_cdr(const Cloud2& m) {
  Cdr c;
  c.value(m.sec);
  c.value(m.nsec);
  c.string(m.frame_id);
  c.value(m.height);
  c.value(m.width);
  c.value<uint32_t>(static_cast<uint32_t>(m.fields.size()));
  for (const auto& f : m.fields) {
    c.string(f.name);
    c.value(f.offset);
    c.value(f.datatype);
    c.value(f.count);
  }
  c.value<uint8_t>(m.is_bigendian);
  c.value(m.point_step);
  c.value(m.row_step);
  c.value<uint32_t>(static_cast<uint32_t>(m.data.size()));
  c.out.append(m.data);
  c.value<uint8_t>(m.is_dense);
  return c.out;
}

McapWriter::McapWriter(Options options) : options_(std::move(options)) {
  file_.append("\x89MCAP0\r\n", 8);
  file_ += header_record("ros2", "lidarq tests");
}

std::string McapWriter::header_record(const std::string& profile, const std::string& library) {
  std::string c;
  put_string(c, profile);
  put_string(c, library);
  return record(0x01, c);
}

std::string McapWriter::message_record(uint16_t channel, uint32_t sequence, uint64_t log_time,
                                       uint64_t publish_time, std::string_view data) {
  std::string c;
  put(c, channel);
  put(c, sequence);
  put(c, log_time);
  put(c, publish_time);
  c.append(data);
  return record(0x05, c);
}

uint16_t McapWriter::add_channel(const std::string& topic, const std::string& schema_name,
                                 const std::string& message_encoding) {
  const auto id = static_cast<uint16_t>(channel_records_.size() + 1);
  std::string s;
  put<uint16_t>(s, id);
  put_string(s, schema_name);
  put_string(s, "ros2msg");
  put_string(s, "# the definition would be here");
  schema_records_.push_back(record(0x03, s));
  std::string c;
  put<uint16_t>(c, id);
  put<uint16_t>(c, id);  // schema id
  put_string(c, topic);
  put_string(c, message_encoding);
  put<uint32_t>(c, 0);  // metadata: an empty map
  channel_records_.push_back(record(0x04, c));
  file_ += schema_records_.back() + channel_records_.back();
  counts_.emplace_back(id, 0);
  return id;
}

void McapWriter::add_message(uint16_t channel, uint64_t log_time, std::string_view data) {
  ++message_count_;
  start_ = std::min(start_, log_time);
  end_ = std::max(end_, log_time);
  counts_[channel - 1].second++;
  std::string r = message_record(channel, sequence_++, log_time, log_time, data);
  if (!options_.chunked) {
    file_ += r;
    return;
  }
  pending_.push_back({channel, log_time, std::move(r)});
  if (static_cast<int>(pending_.size()) >= options_.messages_per_chunk) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (pending_.empty()) return;
  std::string records;
  std::map<uint16_t, std::string> index;  // channel -> (log_time, offset) pairs
  uint64_t t0 = UINT64_MAX, t1 = 0;
  for (const auto& p : pending_) {
    put(index[p.channel], p.log_time);
    put<uint64_t>(index[p.channel], records.size());
    records += p.record;
    t0 = std::min(t0, p.log_time);
    t1 = std::max(t1, p.log_time);
  }
  pending_.clear();
  const std::string compressed = compress(options_.compression, records);
  std::string c;
  put(c, t0);
  put(c, t1);
  put<uint64_t>(c, records.size());
  put<uint32_t>(c, crc(records));
  put_string(c, options_.compression);
  put<uint64_t>(c, compressed.size());
  c += compressed;
  const uint64_t chunk_start = file_.size();
  file_ += record(0x06, c);
  const uint64_t chunk_length = file_.size() - chunk_start;
  std::string offsets;
  const uint64_t index_start = file_.size();
  for (const auto& [channel, pairs] : index) {
    put(offsets, channel);
    put<uint64_t>(offsets, file_.size());
    std::string mi;
    put(mi, channel);
    put_string(mi, pairs);
    file_ += record(0x07, mi);
  }
  std::string ci;
  put(ci, t0);
  put(ci, t1);
  put(ci, chunk_start);
  put(ci, chunk_length);
  put_string(ci, offsets);
  put<uint64_t>(ci, file_.size() - index_start);
  put_string(ci, options_.compression);
  put<uint64_t>(ci, compressed.size());
  put<uint64_t>(ci, records.size());
  chunk_indexes_.push_back(record(0x08, ci));
  ++chunk_count_;
}

std::string McapWriter::finish() {
  flush_chunk();
  std::string de;
  put<uint32_t>(de, crc(file_));
  file_ += record(0x0F, de);
  uint64_t summary_start = 0;
  if (options_.summary) {
    summary_start = file_.size();
    for (std::size_t i = 0; i < schema_records_.size(); ++i)
      file_ += schema_records_[i] + channel_records_[i];
    std::string st;
    put<uint64_t>(st, message_count_);
    put<uint16_t>(st, static_cast<uint16_t>(schema_records_.size()));
    put<uint32_t>(st, static_cast<uint32_t>(channel_records_.size()));
    put<uint32_t>(st, 0);
    put<uint32_t>(st, 0);
    put<uint32_t>(st, chunk_count_);
    put<uint64_t>(st, message_count_ ? start_ : 0);
    put<uint64_t>(st, end_);
    std::string counts;
    for (const auto& [ch, n] : counts_) {
      put(counts, ch);
      put(counts, n);
    }
    put_string(st, counts);
    file_ += record(0x0B, st);
    for (const auto& ci : chunk_indexes_) file_ += ci;
  }
  std::string footer;
  put<uint8_t>(footer, 0x02);
  put<uint64_t>(footer, 20);
  put<uint64_t>(footer, summary_start);
  put<uint64_t>(footer, 0);  // no summary offset section
  const uint32_t summary_crc =
      summary_start ? static_cast<uint32_t>(::crc32(
                          crc(std::string_view(file_).substr(summary_start)),
                          reinterpret_cast<const Bytef*>(footer.data()), 25))
                    : 0;
  put<uint32_t>(footer, summary_crc);
  file_ += footer;
  file_.append("\x89MCAP0\r\n", 8);
  return file_;
}

Status write_rosbag2_sqlite(const std::string& path, const std::vector<BagRecord>& records) {
  std::filesystem::remove(path);
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) {
    sqlite3_close(db);
    return fail(Errc::io, path + ": cannot create");
  }
  auto exec = [&](const std::string& sql) {
    return sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  };
  // rosbag2_storage_default_plugins' sqlite3 schema.
  bool ok = exec("CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);"
                 "INSERT INTO schema VALUES(3, 'humble');"
                 "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
                 "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);"
                 "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
                 "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
                 "CREATE INDEX timestamp_idx ON messages (timestamp ASC);BEGIN;");
  std::map<std::string, int> ids;
  for (const auto& r : records) {
    if (ids.count(r.topic)) continue;
    const int id = static_cast<int>(ids.size()) + 1;
    ids[r.topic] = id;
    ok = ok && exec(fmt::format("INSERT INTO topics VALUES({}, '{}', '{}', 'cdr', '')", id,
                                r.topic, r.type));
  }
  sqlite3_stmt* insert = nullptr;
  ok = ok && sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES(?,?,?)",
                                -1, &insert, nullptr) == SQLITE_OK;
  for (const auto& r : records) {
    if (!ok) break;
    sqlite3_bind_int(insert, 1, ids[r.topic]);
    sqlite3_bind_int64(insert, 2, r.time_ns);
    sqlite3_bind_blob(insert, 3, r.data.data(), static_cast<int>(r.data.size()), SQLITE_STATIC);
    ok = sqlite3_step(insert) == SQLITE_DONE;
    sqlite3_reset(insert);
  }
  sqlite3_finalize(insert);
  ok = ok && exec("COMMIT;");
  sqlite3_close(db);
  if (!ok) return fail(Errc::io, path + ": cannot write the database");
  const auto dir = std::filesystem::path(path).parent_path();
  std::ofstream meta(dir / "metadata.yaml");
  meta << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
       << "  relative_file_paths:\n    - " << std::filesystem::path(path).filename().string()
       << "\n  message_count: " << records.size() << "\n";
  return meta ? Status{} : fail(Errc::io, "cannot write metadata.yaml");
}

namespace {

/// A ROS 1 header field: uint32 length, name=value.
void put_field(std::string& h, std::string_view name, std::string_view value) {
  put<uint32_t>(h, static_cast<uint32_t>(name.size() + 1 + value.size()));
  h.append(name).append("=").append(value);
}

template <class T>
std::string raw(T v) {
  std::string s;
  put(s, v);
  return s;
}

void put_record(std::string& out, const std::string& header, const std::string& data) {
  put<uint32_t>(out, static_cast<uint32_t>(header.size()));
  out += header;
  put<uint32_t>(out, static_cast<uint32_t>(data.size()));
  out += data;
}

}  // namespace

std::string unindexed_ros1_bag(const std::vector<BagRecord>& records) {
  std::string bag = "#ROSBAG V2.0\n";
  std::string h;
  put_field(h, "op", raw<uint8_t>(0x03));
  put_field(h, "index_pos", raw<uint64_t>(0));
  put_field(h, "conn_count", raw<uint32_t>(0));
  put_field(h, "chunk_count", raw<uint32_t>(1));
  put_record(bag, h, std::string());
  std::map<std::string, uint32_t> conns;
  std::string chunk;
  for (const auto& r : records) {
    if (!conns.count(r.topic)) {
      const auto id = static_cast<uint32_t>(conns.size());
      conns[r.topic] = id;
      std::string ch, cd;
      put_field(ch, "op", raw<uint8_t>(0x07));
      put_field(ch, "conn", raw(id));
      put_field(ch, "topic", r.topic);
      put_field(cd, "topic", r.topic);
      put_field(cd, "type", r.type);
      put_field(cd, "md5sum", "*");
      put_record(chunk, ch, cd);
    }
    std::string mh;
    put_field(mh, "op", raw<uint8_t>(0x02));
    put_field(mh, "conn", raw(conns[r.topic]));
    const uint64_t t = (static_cast<uint64_t>(r.time_ns % 1000000000) << 32) |
                       static_cast<uint64_t>(r.time_ns / 1000000000);
    put_field(mh, "time", raw(t));
    put_record(chunk, mh, r.data);
  }
  std::string ch;
  put_field(ch, "op", raw<uint8_t>(0x05));
  put_field(ch, "compression", "none");
  put_field(ch, "size", raw(static_cast<uint32_t>(chunk.size())));
  put_record(bag, ch, chunk);
  return bag;
}

Status write_ros1_bags(const std::vector<std::pair<std::string, std::string>>& bags,
                       const std::vector<BagRecord>& records) {
  const std::string& path = bags.front().first;
  const std::string manifest = path + ".manifest";
  std::ofstream m(manifest);
  for (std::size_t i = 0; i < records.size(); ++i) {
    const std::string msg = fmt::format("{}.msg{}", path, i);
    std::ofstream(msg, std::ios::binary) << records[i].data;
    m << records[i].topic << '\t' << records[i].type << '\t' << records[i].time_ns << '\t' << msg
      << '\n';
  }
  m.close();
  std::string cmd = fmt::format("/usr/bin/python3 '{}' '{}'", LIDARQ_ROS1_WRITER, manifest);
  for (const auto& [out, compression] : bags) cmd += fmt::format(" '{}' {}", out, compression);
  const int rc = std::system(cmd.c_str());
  for (std::size_t i = 0; i < records.size(); ++i)
    std::filesystem::remove(fmt::format("{}.msg{}", path, i));
  std::filesystem::remove(manifest);
  if (rc != 0) return fail(Errc::io, fmt::format("{} failed ({})", cmd, rc));
  return {};
}

}  // namespace lidarq::test
