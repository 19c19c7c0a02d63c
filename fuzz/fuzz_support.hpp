#pragma once
// What every fuzz target shares: the input as a file the path-taking readers can open, and
// the invariants a reader's successful result must hold.
//
// The readers take paths (they read the whole file with one read), so rather than add a
// second, in-memory entry point to each, the input is written to a memfd and the reader opens
// /proc/self/fd/N: the same code path a real file takes, open/fstat/read included.

#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdio>
#include <cstdint>
#include <string>

#include "lidarq/point_cloud.hpp"
#include "lidarq/quote_bytes.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq::fuzz {

/// Stops the fuzzer with a crash it reports, saying which invariant of a returned value did not
/// hold (the trap alone would not: the checks are inlined).
#define LIDARQ_FUZZ_REQUIRE(cond)                                                        \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "invariant failed: %s at %s:%d\n", #cond, __FILE__, __LINE__); \
      __builtin_trap();                                                                  \
    }                                                                                    \
  } while (0)

/// Writes `data` to one memfd (made once per process) and returns a path that opens it.
inline std::string as_file(const uint8_t* data, std::size_t size) {
  static const int fd = ::memfd_create("lidarq-fuzz", MFD_CLOEXEC);
  LIDARQ_FUZZ_REQUIRE(fd >= 0);
  LIDARQ_FUZZ_REQUIRE(::ftruncate(fd, 0) == 0);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t put = ::pwrite(fd, data + done, size - done, static_cast<off_t>(done));
    LIDARQ_FUZZ_REQUIRE(put > 0);
    done += static_cast<std::size_t>(put);
  }
  return "/proc/self/fd/" + std::to_string(fd);
}

/// A cloud as readers promise it: x, y, z, intensity of one length; ring and label empty or
/// of that length too.
inline void require_consistent(const PointCloud& c) {
  const std::size_t n = c.x.size();
  LIDARQ_FUZZ_REQUIRE(c.y.size() == n && c.z.size() == n && c.intensity.size() == n);
  LIDARQ_FUZZ_REQUIRE(c.ring.empty() || c.ring.size() == n);
  LIDARQ_FUZZ_REQUIRE(c.label.empty() || c.label.size() == n);
}

/// An image whose buffers match its geometry.
inline void require_consistent(const RangeImage& im) {
  LIDARQ_FUZZ_REQUIRE(im.rows() > 0 && im.cols() > 0);
  const std::size_t px = static_cast<std::size_t>(im.rows()) * static_cast<std::size_t>(im.cols());
  LIDARQ_FUZZ_REQUIRE(im.range.size() == px && im.intensity.size() == px);
}

/// An error's message is one line that is not empty, of printable UTF-8 (the CLI prints it as
/// is, and writes it into JSON records): quote_bytes, which escapes anything else, leaves it
/// unchanged.
inline void require_one_line(const std::string& message) {
  LIDARQ_FUZZ_REQUIRE(!message.empty());
  LIDARQ_FUZZ_REQUIRE(message.find('\n') == std::string::npos);
  LIDARQ_FUZZ_REQUIRE(quote_bytes(message) == message);
}

}  // namespace lidarq::fuzz
