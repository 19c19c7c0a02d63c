// NumPy .npy range images: a (rows, cols, 2) float32 or float64 array of (range, intensity),
// and the writer the tests make fixtures with.
//
// Decisions: versions 1.0, 2.0 and 3.0 are read; byte order '<', '|' or '=' (this host is
// little-endian), '>' is refused. fortran_order True is read too (the strides differ, the
// values do not). A range of 0 means no return, as in a projected image; a range that is NaN,
// infinite or negative, or a non-finite intensity on a pixel with a return, is an error naming
// the first such pixel: an image has no place to count invalid pixels, and quietly turning them
// into "no return" would hide a broken export. The data must be exactly the size the shape
// says: a file cut short, or with bytes after the array, is refused before any allocation.

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "lidarq/io.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

static_assert(std::endian::native == std::endian::little,
              "the .npy reader copies little-endian data as it is");

namespace {

constexpr std::string_view kMagic = "\x93NUMPY";

struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<uint64_t> shape;
};

// A parser of the one Python literal numpy writes: a dict of str keys whose values are a str,
// a bool or a tuple of ints. Anything else is "bad header".
class HeaderParser {
 public:
  explicit HeaderParser(std::string_view text) : s_(text) {}

  std::optional<std::string> parse(NpyHeader& h) {
    bool have_descr = false, have_order = false, have_shape = false;
    if (!eat('{')) return "expected '{'";
    while (!eat('}')) {
      std::string key;
      if (!string(key)) return "expected a quoted key";
      if (!eat(':')) return fmt::format("expected ':' after '{}'", quote_bytes(key, kQuotedBytes));
      if (key == "descr") {
        if (!string(h.descr)) return "'descr' is not a string";
        have_descr = true;
      } else if (key == "fortran_order") {
        if (!boolean(h.fortran_order)) return "'fortran_order' is not True or False";
        have_order = true;
      } else if (key == "shape") {
        if (!tuple(h.shape)) return "'shape' is not a tuple of integers";
        have_shape = true;
      } else {
        return fmt::format("unexpected key '{}'", quote_bytes(key, kQuotedBytes));
      }
      if (!eat(',')) {
        if (!eat('}')) return "expected ',' or '}'";
        break;
      }
    }
    skip();
    if (pos_ != s_.size()) return "unexpected text after the dict";
    if (!have_descr || !have_order || !have_shape)
      return "missing 'descr', 'fortran_order' or 'shape'";
    return std::nullopt;
  }

 private:
  void skip() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\n' || s_[pos_] == '\t')) ++pos_;
  }
  bool eat(char c) {
    skip();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool string(std::string& out) {
    skip();
    if (pos_ >= s_.size() || (s_[pos_] != '\'' && s_[pos_] != '"')) return false;
    char quote = s_[pos_++];
    std::size_t end = s_.find(quote, pos_);
    if (end == std::string_view::npos) return false;
    out = std::string(s_.substr(pos_, end - pos_));
    // Python writes control characters escaped; raw ones are corruption, and quoted in an
    // error they would break its one line (found by fuzz_npy).
    for (char c : out)
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
    pos_ = end + 1;
    return true;
  }
  bool boolean(bool& out) {
    skip();
    for (auto [word, value] : {std::pair{"True", true}, std::pair{"False", false}}) {
      std::string_view w = word;
      if (s_.substr(pos_, w.size()) == w) {
        pos_ += w.size();
        out = value;
        return true;
      }
    }
    return false;
  }
  bool integer(uint64_t& out) {
    skip();
    std::size_t start = pos_;
    out = 0;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') {
      if (out > (std::numeric_limits<uint64_t>::max() - 9) / 10) return false;
      out = out * 10 + static_cast<uint64_t>(s_[pos_++] - '0');
    }
    if (pos_ < s_.size() && s_[pos_] == 'L') ++pos_;  // Python 2 longs
    return pos_ > start;
  }
  bool tuple(std::vector<uint64_t>& out) {
    if (!eat('(')) return false;
    out.clear();
    while (!eat(')')) {
      uint64_t v = 0;
      if (!integer(v)) return false;
      out.push_back(v);
      if (!eat(',')) return eat(')');
    }
    return true;
  }

  std::string_view s_;
  std::size_t pos_ = 0;
};

uint32_t read_le(const char* p, int bytes) {
  uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

std::string shape_text(const std::vector<uint64_t>& shape) {
  return shape.size() == 1 ? fmt::format("({},)", shape[0])
                           : fmt::format("({})", fmt::join(shape, ", "));
}

}  // namespace

namespace {

// The image of a .npy file's bytes into `image`, its vectors resized (not reallocated once
// large enough).
Status read_npy_bytes(std::string_view file, const std::string& file_path,
                      const ImageGeometry& angles, RangeImage& image) {
  // The path as every message shows it; built only for a message.
  auto path = [&] { return quote_bytes(file_path); };
  auto bad = [&](const std::string& what) { return fail(Errc::parse, path() + ": " + what); };

  // Preamble: magic, version, header length (2 bytes in v1, 4 in v2 and v3).
  if (file.substr(0, kMagic.size()) != kMagic) return bad("not a .npy file (bad magic)");
  if (file.size() < 8) return bad("truncated .npy preamble");
  const int major = static_cast<unsigned char>(file[6]);
  if (major < 1 || major > 3)
    return fail(Errc::unsupported, fmt::format("{}: .npy version {}.{} not supported", path(),
                                               major, static_cast<unsigned char>(file[7])));
  const int len_bytes = major == 1 ? 2 : 4;
  const std::size_t preamble = 8 + static_cast<std::size_t>(len_bytes);
  if (file.size() < preamble) return bad("truncated .npy preamble");
  const std::size_t header_len = read_le(file.data() + 8, len_bytes);
  if (header_len > file.size() - preamble)
    return bad(fmt::format("header of {} bytes runs past the end of the file", header_len));

  // One header per thread, reused: its shape would otherwise be an allocation every frame.
  thread_local NpyHeader h;
  h.descr.clear();
  h.fortran_order = false;
  h.shape.clear();
  if (auto err = HeaderParser(file.substr(preamble, header_len)).parse(h))
    return bad("bad header: " + *err);

  // dtype: float32 or float64, little-endian.
  std::size_t item = 0;
  if (h.descr.size() == 3 && (h.descr[0] == '<' || h.descr[0] == '|' || h.descr[0] == '=') &&
      h.descr[1] == 'f' && (h.descr[2] == '4' || h.descr[2] == '8'))
    item = h.descr[2] == '4' ? 4 : 8;
  if (item == 0)
    return fail(Errc::unsupported, fmt::format("{}: dtype '{}' not supported (float32 or float64 "
                                               "expected, little-endian)", path(),
                                               quote_bytes(h.descr, kQuotedBytes)));

  // shape: (rows, cols, 2), each dimension small enough that rows * cols fits an int.
  if (h.shape.size() != 3 || h.shape[2] != 2 || h.shape[0] == 0 || h.shape[1] == 0)
    return bad(fmt::format("shape {} is not (rows, cols, 2) with rows, cols > 0",
                           shape_text(h.shape)));
  const uint64_t max_pixels = static_cast<uint64_t>(std::numeric_limits<int>::max());
  if (h.shape[0] > max_pixels || h.shape[1] > max_pixels ||
      h.shape[0] * h.shape[1] > max_pixels)
    return bad(fmt::format("shape {} is too large for a range image", shape_text(h.shape)));
  const auto rows = static_cast<std::size_t>(h.shape[0]);
  const auto cols = static_cast<std::size_t>(h.shape[1]);
  const std::size_t pixels = rows * cols;
  const std::size_t need = pixels * 2 * item;  // < 2^31 * 16: no overflow in 64 bits
  const std::size_t have = file.size() - preamble - header_len;
  if (have < need)
    return bad(fmt::format("truncated: shape {} needs {} bytes of data, the file has {}",
                           shape_text(h.shape), need, have));
  if (have > need)
    return bad(fmt::format("{} bytes after the {} array", have - need, shape_text(h.shape)));
  if (!angles.row_elevation_deg.empty() && angles.row_elevation_deg.size() != rows)
    return fail(Errc::invalid_argument,
                fmt::format("{}: {} rows, but the geometry's elevation table has {}", path(), rows,
                            angles.row_elevation_deg.size()));

  image.geometry = angles;
  image.geometry.rows = static_cast<int>(rows);
  image.geometry.cols = static_cast<int>(cols);
  image.range.resize(pixels);
  image.intensity.resize(pixels);
  const char* data = file.data() + preamble + header_len;
  // Element (u, v, c) in units of items: C order is u*cols*2 + v*2 + c, Fortran u + rows*(v +
  // cols*c).
  const std::size_t su = h.fortran_order ? 1 : cols * 2;
  const std::size_t sv = h.fortran_order ? rows : 2;
  const std::size_t sc = h.fortran_order ? rows * cols : 1;
  auto value = [&](std::size_t index) -> double {
    const char* p = data + index * item;
    if (item == 4) {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    double d;
    std::memcpy(&d, p, 8);
    return d;
  };
  for (std::size_t u = 0; u < rows; ++u) {
    for (std::size_t v = 0; v < cols; ++v) {
      const std::size_t base = u * su + v * sv;
      const auto r = static_cast<float>(value(base));
      const auto i = static_cast<float>(value(base + sc));
      const char* problem = std::isnan(r)  ? "range is NaN"
                            : std::isinf(r) ? "range is infinite"
                            : r < 0         ? "range is negative"
                            : r > 0 && !std::isfinite(i) ? "intensity is not finite"
                                                          : nullptr;
      if (problem) return bad(fmt::format("pixel ({},{}) {}", u, v, problem));
      image.range[u * cols + v] = r;
      image.intensity[u * cols + v] = i;
    }
  }
  return {};
}

}  // namespace

Result<RangeImage> read_npy_range_image(const std::string& file_path, const ImageGeometry& angles) {
  auto bytes = io::read_file(file_path);
  if (!bytes) return bytes.error();
  RangeImage image;
  LIDARQ_TRY(read_npy_bytes(*bytes, file_path, angles, image));
  return image;
}

Status read_npy_into(const std::string& file_path, const ImageGeometry& angles, RangeImage& out,
                     ReadBuffers& buffers) {
  auto bytes = io::read_file_into(file_path, buffers.impl().bytes);
  if (!bytes) return bytes.error();
  return read_npy_bytes(*bytes, file_path, angles, out);
}


Status write_npy(const std::string& path, const RangeImage& image, NpyDtype dtype) {
  const bool f64 = dtype == NpyDtype::float64;
  std::string header = fmt::format("{{'descr': '{}', 'fortran_order': False, 'shape': ({}, {}, 2), }}",
                                   f64 ? "<f8" : "<f4", image.rows(), image.cols());
  // numpy pads with spaces so that the data starts on a 64-byte boundary, ending with '\n'.
  const std::size_t preamble = kMagic.size() + 4;
  header.append(63 - (preamble + header.size()) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic);
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>(header.size() >> 8));
  out += header;
  const std::size_t pixels = image.range.size();
  for (std::size_t p = 0; p < pixels; ++p) {
    for (float value : {image.range[p], image.intensity[p]}) {
      if (f64) {
        double d = value;
        out.append(reinterpret_cast<const char*>(&d), sizeof d);
      } else {
        out.append(reinterpret_cast<const char*>(&value), sizeof value);
      }
    }
  }
  return io::write_file(path, out);
}

}  // namespace lidarq
