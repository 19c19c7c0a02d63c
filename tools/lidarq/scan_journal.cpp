#include "scan_journal.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

#include <fmt/format.h>

namespace lidarq::cli {

namespace {

Error os_error(const std::string& path, const char* what) {
  return fail(Errc::io, fmt::format("{}: {}: {}", path, what, std::strerror(errno)));
}

Status write_all(int fd, const std::string& text, const std::string& path) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return os_error(path, "cannot write");
    done += static_cast<std::size_t>(n);
  }
  return {};
}

// Reads the complete lines of `path` as records and, once `check` accepts them, cuts off a
// partial last line.
Status recover(const std::string& path, int fd, std::vector<Json>* existing,
               const ScanJournal::Check& check) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return os_error(path, "cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  const std::size_t complete = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
  std::size_t begin = 0;
  int line_no = 0;
  std::vector<Json> records;
  while (begin < complete) {
    const std::size_t end = text.find('\n', begin);
    ++line_no;
    auto record = Json::parse(text.begin() + static_cast<std::ptrdiff_t>(begin),
                              text.begin() + static_cast<std::ptrdiff_t>(end), nullptr, false);
    if (record.is_discarded() || !record.is_object() || !record.contains("source"))
      return fail(Errc::parse,
                  fmt::format("{}: line {}: not a lidarq scan record; not resuming into it",
                              path, line_no));
    records.push_back(std::move(record));
    begin = end + 1;
  }
  if (check) LIDARQ_TRY(check(records));
  if (existing) *existing = std::move(records);
  if (complete < text.size() && ::ftruncate(fd, static_cast<off_t>(complete)) != 0)
    return os_error(path, "cannot cut off the partial last record");
  return {};
}

}  // namespace

std::string dump_line(const Json& record) {
  return record.dump(-1, ' ', false, Json::error_handler_t::replace) + '\n';
}

ScanJournal::ScanJournal(ScanJournal&& o) noexcept
    : path_(std::move(o.path_)), fd_(std::exchange(o.fd_, -1)), last_sync_(o.last_sync_) {}

ScanJournal& ScanJournal::operator=(ScanJournal&& o) noexcept {
  if (this != &o) {
    (void)close();
    path_ = std::move(o.path_);
    fd_ = std::exchange(o.fd_, -1);
    last_sync_ = o.last_sync_;
  }
  return *this;
}

ScanJournal::~ScanJournal() { (void)close(); }

Result<ScanJournal> ScanJournal::open(const std::string& path, Mode mode,
                                      std::vector<Json>* existing, const Check& check) {
  ScanJournal j;
  j.path_ = path;
  j.last_sync_ = std::chrono::steady_clock::now();
  if (path.empty()) {
    j.fd_ = STDOUT_FILENO;
    return j;
  }
  int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC;
  if (mode == Mode::overwrite) flags |= O_TRUNC;
  j.fd_ = ::open(path.c_str(), flags, 0644);
  if (j.fd_ < 0) return os_error(path, "cannot open for writing");
  struct stat st {};
  if (::fstat(j.fd_, &st) != 0) return os_error(path, "cannot stat");
  if (mode == Mode::create && st.st_size > 0)
    return fail(Errc::invalid_argument,
                fmt::format("{}: exists and holds records: --resume to continue that scan, "
                            "--force to start again",
                            path));
  if (mode == Mode::resume) LIDARQ_TRY(recover(path, j.fd_, existing, check));
  return j;
}

Status ScanJournal::append(const Json& record) {
  LIDARQ_TRY(write_all(fd_, dump_line(record), path_.empty() ? "stdout" : path_));
  if (std::chrono::steady_clock::now() - last_sync_ >= std::chrono::seconds(1)) return sync();
  return {};
}

Status ScanJournal::sync() {
  last_sync_ = std::chrono::steady_clock::now();
  if (path_.empty()) return {};
  if (::fdatasync(fd_) != 0) return os_error(path_, "cannot sync");
  return {};
}

Status ScanJournal::close() {
  if (fd_ < 0) return {};
  Status synced = sync();
  const int fd = std::exchange(fd_, -1);
  if (fd != STDOUT_FILENO && ::close(fd) != 0 && synced) return os_error(path_, "cannot close");
  return synced;
}

Status write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return os_error(tmp, "cannot create");
  Status ok = write_all(fd, text, tmp);
  if (ok && ::fdatasync(fd) != 0) ok = os_error(tmp, "cannot sync");
  if (::close(fd) != 0 && ok) ok = os_error(tmp, "cannot close");
  if (ok && std::rename(tmp.c_str(), path.c_str()) != 0)
    ok = os_error(path, "cannot rename the finished file into place");
  if (!ok) ::unlink(tmp.c_str());
  return ok;
}

}  // namespace lidarq::cli
