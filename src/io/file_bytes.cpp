#include "io/file_bytes.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "lidarq/quote_bytes.hpp"

namespace lidarq::io {

namespace {

Error system_error(const std::string& path, const char* what, int err) {
  return fail(Errc::io, quote_bytes(path) + ": " + what + ": " + std::strerror(err));
}

// Closes the descriptor on every return path.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

Result<std::string> read_file(const std::string& path) {
  Fd f{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (f.fd < 0) return system_error(path, "cannot open", errno);
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) return system_error(path, "cannot stat", errno);
  if (S_ISDIR(st.st_mode)) return system_error(path, "cannot read", EISDIR);
  std::string bytes;
  // The size is a hint only (pipes and /proc files report 0): read until end of file.
  // One byte more than the size, so that the read which finds end of file has room and the
  // buffer is not doubled (and the file copied) just to learn that: peak memory 1x, not 3x.
  bytes.resize(S_ISREG(st.st_mode) ? static_cast<std::size_t>(st.st_size) + 1 : 0);
  std::size_t have = 0;
  for (;;) {
    if (have == bytes.size()) bytes.resize(bytes.size() < 4096 ? 4096 : bytes.size() * 2);
    ssize_t got = ::read(f.fd, bytes.data() + have, bytes.size() - have);
    if (got < 0) {
      if (errno == EINTR) continue;
      return system_error(path, "cannot read", errno);
    }
    if (got == 0) break;
    have += static_cast<std::size_t>(got);
  }
  bytes.resize(have);
  return bytes;
}

void ByteBuffer::grow(std::size_t capacity, std::size_t keep) {
  auto bigger = std::make_unique_for_overwrite<char[]>(capacity);
  if (keep > 0) std::memcpy(bigger.get(), data_.get(), keep);
  data_ = std::move(bigger);
  capacity_ = capacity;
}

Result<std::string_view> read_file_into(const std::string& path, ByteBuffer& buffer) {
  Fd f{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (f.fd < 0) return system_error(path, "cannot open", errno);
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) return system_error(path, "cannot stat", errno);
  if (S_ISDIR(st.st_mode)) return system_error(path, "cannot read", EISDIR);
  // As read_file: room for one byte past the reported size, so the read that meets end of
  // file needs no growth; an eighth more so that files a little larger than the last still fit.
  const std::size_t hint = S_ISREG(st.st_mode) ? static_cast<std::size_t>(st.st_size) + 1 : 0;
  if (buffer.capacity_ < hint) buffer.grow(hint + hint / 8, 0);
  std::size_t have = 0;
  for (;;) {
    if (have == buffer.capacity_)
      buffer.grow(buffer.capacity_ < 4096 ? 4096 : buffer.capacity_ * 2, have);
    ssize_t got = ::read(f.fd, buffer.data_.get() + have, buffer.capacity_ - have);
    if (got < 0) {
      if (errno == EINTR) continue;
      return system_error(path, "cannot read", errno);
    }
    if (got == 0) break;
    have += static_cast<std::size_t>(got);
  }
  buffer.size_ = have;
  return buffer.view();
}

Status check_file_path(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return system_error(path, "cannot open", errno);
  if (S_ISDIR(st.st_mode)) return system_error(path, "cannot read", EISDIR);
  return {};
}

Status write_file(const std::string& path, std::string_view bytes) {
  Fd f{::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)};
  if (f.fd < 0) return system_error(path, "cannot create", errno);
  while (!bytes.empty()) {
    ssize_t put = ::write(f.fd, bytes.data(), bytes.size());
    if (put < 0) {
      if (errno == EINTR) continue;
      return system_error(path, "cannot write", errno);
    }
    bytes.remove_prefix(static_cast<std::size_t>(put));
  }
  int fd = f.fd;
  f.fd = -1;
  if (::close(fd) != 0) return system_error(path, "cannot write", errno);
  return {};
}

Result<uint16_t> ring_from_number(double value) {
  if (!std::isfinite(value) || value != std::floor(value) || value < 0 || value > 65535)
    return fail(Errc::parse, fmt::format("ring {} is not an integer in [0, 65535]", value));
  return static_cast<uint16_t>(value);
}

}  // namespace lidarq::io

namespace lidarq {
ReadBuffers::ReadBuffers() : impl_(std::make_unique<Impl>()) {}
ReadBuffers::~ReadBuffers() = default;
}  // namespace lidarq
