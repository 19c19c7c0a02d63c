#include "output.hpp"

#include <cerrno>
#include <cstring>

namespace lidarq::cli {

namespace {

Error io_error(const std::string& path, const char* what) {
  return fail(Errc::io, path + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

JsonlSink::~JsonlSink() {
  if (file_) {
    std::fclose(file_);
    std::remove(tmp_.c_str());
  }
}

Status JsonlSink::open(const std::string& path) {
  path_ = path;
  if (path.empty()) {
    file_ = nullptr;
    return {};
  }
  tmp_ = path + ".tmp";
  file_ = std::fopen(tmp_.c_str(), "w");
  if (!file_) return io_error(tmp_, "cannot create");
  return {};
}

Status JsonlSink::write(const std::string& line) {
  std::FILE* f = path_.empty() ? stdout : file_;
  if (std::fputs(line.c_str(), f) < 0 || std::fputc('\n', f) == EOF || std::fflush(f) != 0)
    return io_error(path_.empty() ? std::string("stdout") : tmp_, "cannot write");
  return {};
}

Status JsonlSink::commit() {
  if (path_.empty()) return {};
  std::FILE* f = file_;
  file_ = nullptr;
  if (std::fclose(f) != 0) {
    auto err = io_error(tmp_, "cannot write");
    std::remove(tmp_.c_str());
    return err;
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    auto err = io_error(path_, "cannot rename the finished output into place");
    std::remove(tmp_.c_str());
    return err;
  }
  return {};
}

}  // namespace lidarq::cli
