// The rosbag2 SQLite reader, and the few lines of metadata.yaml a bag directory needs.

#include "io/ros/rosbag2_sqlite.hpp"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <utility>

#include <fmt/format.h>

namespace lidarq::ros {

namespace {

struct DbClose {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtFinalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbClose>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalize>;

std::string column_text(sqlite3_stmt* s, int i) {
  const auto* p = sqlite3_column_text(s, i);
  return p ? std::string(reinterpret_cast<const char*>(p)) : std::string();
}

class SqliteReader final : public MessageReader {
 public:
  explicit SqliteReader(Db db) : db_(std::move(db)) {}

  std::string kind() const override { return "rosbag2-sqlite"; }

  Result<std::vector<BagTopic>> topics() override {
    // Counts and times per topic from the messages table: a scan of its small columns only
    // (the data blobs sit in overflow pages, which SQLite does not read for these).
    auto stmt = prepare(
        "SELECT t.id, t.name, t.type, t.serialization_format, COUNT(m.id), MIN(m.timestamp), "
        "MAX(m.timestamp) FROM topics t LEFT JOIN messages m ON m.topic_id = t.id "
        "GROUP BY t.id ORDER BY t.name");
    if (!stmt) return stmt.error();
    std::vector<BagTopic> out;
    int rc;
    while ((rc = sqlite3_step(stmt->get())) == SQLITE_ROW) {
      sqlite3_stmt* s = stmt->get();
      BagTopic t;
      ids_.emplace_back(column_text(s, 1), sqlite3_column_int64(s, 0));
      t.name = column_text(s, 1);
      t.type = column_text(s, 2);
      const std::string format = column_text(s, 3);
      t.encoding = format == "ros1" ? MessageEncoding::ros1 : MessageEncoding::cdr;
      formats_.emplace_back(t.name, format);
      t.messages = sqlite3_column_int64(s, 4);
      if (t.messages > 0) {
        t.start_ns = sqlite3_column_int64(s, 5);
        t.end_ns = sqlite3_column_int64(s, 6);
      }
      out.push_back(std::move(t));
    }
    if (rc != SQLITE_DONE) return error("reading the topics");
    return out;
  }

  Status select(const BagTopic& topic) override {
    for (const auto& [name, format] : formats_)
      if (name == topic.name && format != "cdr" && format != "ros1")
        return fail(Errc::unsupported,
                    fmt::format("topic {} has serialization format '{}' (lidarq reads cdr)",
                                quote_bytes(name), quote_bytes(format)));
    topic_id_ = -1;
    for (const auto& [name, i] : ids_)
      if (name == topic.name) topic_id_ = i;
    topic_messages_ = topic.messages;
    return query(0);
  }

  Result<int64_t> skip(int64_t n) override {
    // From the front, SQLite's OFFSET passes the rows without reading their data.
    if (rows_ > 0 || !messages_ || n <= 0) return MessageReader::skip(n);
    const int64_t k = std::min(n, topic_messages_);
    LIDARQ_TRY(query(k));
    rows_ = k;
    return k;
  }

  Result<std::optional<BagMessage>> next() override {
    fatal_ = false;
    if (!messages_) return std::optional<BagMessage>();
    const int rc = sqlite3_step(messages_.get());
    if (rc == SQLITE_DONE) {
      messages_.reset();
      return std::optional<BagMessage>();
    }
    if (rc != SQLITE_ROW) {
      fatal_ = true;
      Error e = error("reading a message");
      messages_.reset();
      return e;
    }
    ++rows_;
    const auto* blob = static_cast<const char*>(sqlite3_column_blob(messages_.get(), 1));
    const int n = sqlite3_column_bytes(messages_.get(), 1);
    return std::optional<BagMessage>(BagMessage{
        sqlite3_column_int64(messages_.get(), 0),
        blob ? std::string_view(blob, static_cast<std::size_t>(n)) : std::string_view()});
  }

  bool fatal() const override { return fatal_; }
  uint64_t position() const override { return static_cast<uint64_t>(rows_); }

 private:
  /// The topic's messages from the `offset`-th on. Insertion (rowid) order, which is receive
  /// order: ORDER BY timestamp would sort the whole table first, in memory or temp files, for
  /// a 10 GB bag.
  Status query(int64_t offset) {
    auto stmt = prepare(
        "SELECT timestamp, data FROM messages WHERE topic_id = ? ORDER BY id LIMIT -1 OFFSET ?");
    if (!stmt) return stmt.error();
    sqlite3_bind_int64(stmt->get(), 1, topic_id_);
    sqlite3_bind_int64(stmt->get(), 2, offset);
    messages_ = std::move(stmt).value();
    return {};
  }

  Result<Stmt> prepare(const char* sql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_.get(), sql, -1, &s, nullptr) != SQLITE_OK) {
      sqlite3_finalize(s);
      return error("not a rosbag2 database");
    }
    return Stmt(s);
  }
  Error error(const char* what) const {
    return fail(Errc::parse, fmt::format("{}: {}", what, sqlite3_errmsg(db_.get())));
  }

  Db db_;
  std::vector<std::pair<std::string, int64_t>> ids_;
  std::vector<std::pair<std::string, std::string>> formats_;
  Stmt messages_;
  int64_t topic_id_ = -1, topic_messages_ = 0;
  int64_t rows_ = 0;
  bool fatal_ = false;
};

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r'\"");
  const auto e = s.find_last_not_of(" \t\r'\"");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

bool is_sqlite(std::string_view head) {
  return head.substr(0, 16) == std::string_view("SQLite format 3\0", 16);
}

Result<std::unique_ptr<MessageReader>> open_rosbag2_sqlite(const std::string& path) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  Db db(raw);
  if (rc != SQLITE_OK)
    return fail(Errc::io, fmt::format("cannot open: {}", raw ? sqlite3_errmsg(raw) : "no memory"));
  return std::unique_ptr<MessageReader>(std::make_unique<SqliteReader>(std::move(db)));
}

Result<std::vector<std::string>> rosbag2_files(const std::string& dir) {
  const auto meta = std::filesystem::path(dir) / "metadata.yaml";
  std::ifstream in(meta);
  if (!in) return fail(Errc::io, "cannot open metadata.yaml");
  // Only `relative_file_paths:` and its `- name` items are needed: a line scan, not a YAML
  // parser.
  std::vector<std::string> files;
  std::string line;
  bool in_list = false;
  std::size_t indent = 0;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    if (line.compare(first, 20, "relative_file_paths:") == 0) {
      in_list = true;
      indent = first;
      continue;
    }
    if (!in_list) continue;
    if (line[first] == '-' && first >= indent) {
      files.push_back((std::filesystem::path(dir) / trim(line.substr(first + 1))).string());
    } else {
      in_list = false;
    }
  }
  if (files.empty()) return fail(Errc::parse, "metadata.yaml lists no relative_file_paths");
  return files;
}

}  // namespace lidarq::ros
