// pread-based reads of container files.

#include "io/ros/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include <fmt/format.h>

namespace lidarq::ros {

InputFile::InputFile(InputFile&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), size_(other.size_) {}

InputFile& InputFile::operator=(InputFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    size_ = other.size_;
  }
  return *this;
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

Result<InputFile> InputFile::open(const std::string& path) {
  InputFile f;
  f.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (f.fd_ < 0) return fail(Errc::io, fmt::format("cannot open: {}", std::strerror(errno)));
  struct stat st {};
  if (::fstat(f.fd_, &st) != 0)
    return fail(Errc::io, fmt::format("cannot stat: {}", std::strerror(errno)));
  if (S_ISDIR(st.st_mode)) return fail(Errc::io, "cannot read: Is a directory");
  f.size_ = static_cast<uint64_t>(st.st_size);
  return f;
}

Status InputFile::check(uint64_t offset, uint64_t n) const {
  if (offset > size_ || n > size_ - offset)
    return fail(Errc::parse, fmt::format("truncated: {} bytes at byte {} pass the end ({} bytes)",
                                         n, offset, size_));
  // No record of a recording needs more; a corrupt length must not exhaust memory.
  if (n > kMaxRead)
    return fail(Errc::parse, fmt::format("a {}-byte record at byte {} is larger than lidarq reads "
                                         "({} bytes)", n, offset, kMaxRead));
  return {};
}

Status InputFile::read_into(uint64_t offset, uint64_t n, char* out) const {
  uint64_t done = 0;
  while (done < n) {
    const ssize_t got = ::pread(fd_, out + done, n - done, static_cast<off_t>(offset + done));
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) return fail(Errc::io, fmt::format("cannot read: {}", std::strerror(errno)));
    if (got == 0)
      return fail(Errc::parse, fmt::format("truncated at byte {}", offset + done));
    done += static_cast<uint64_t>(got);
  }
  return {};
}

Status InputFile::read_at(uint64_t offset, uint64_t n, std::string& out) const {
  LIDARQ_TRY(check(offset, n));
  out.resize(n);
  return read_into(offset, n, out.data());
}

Status InputFile::read_at(uint64_t offset, uint64_t n, ByteBuffer& out) const {
  LIDARQ_TRY(check(offset, n));
  return read_into(offset, n, out.resize(n));
}

}  // namespace lidarq::ros
