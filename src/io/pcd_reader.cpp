// PCD files without PCL. The header is read line by line into a layout, checked as a whole
// (every per-field list as long as FIELDS, WIDTH x HEIGHT = POINTS, the data the file can
// hold), and only then is anything the size of the data allocated: a header claiming 2^31
// points in a 1 kB file fails before any allocation.
//
// Decisions where the format leaves room: header keywords may come in any order before DATA
// but none twice; an unknown keyword is an error (it is not a PCD this reader understands);
// '#' lines are comments; COUNT defaults to 1, HEIGHT to 1 and POINTS to WIDTH x HEIGHT; bytes
// after the binary data are ignored; ascii data is a stream of numbers, POINTS x (sum of
// COUNTs) of them, and anything after them is an error.

#include <lzf.h>

#include <algorithm>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io/file_bytes.hpp"
#include "io/pcd_layout.hpp"
#include "io/point_fields.hpp"
#include "io/scalar.hpp"
#include "io/text_cursor.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

namespace {

using io::Channel;

// A token or a field name from the header, as a message shows it.
std::string shown(std::string_view token) { return quote_bytes(token, kQuotedBytes); }
using io::Scalar;

using Field = io::PcdField;
using Header = io::PcdHeader;

// Uncompressed binary_compressed data beyond this is refused before allocating.
constexpr uint64_t kMaxUncompressed = uint64_t{1} << 30;
// Far above any real record, and small enough that points x point size cannot overflow.
constexpr uint64_t kMaxCount = 1 << 20;
constexpr uint64_t kMaxPoints = uint64_t{1} << 32;
// With kMaxPoints, keeps points x record size below 2^56.
constexpr std::size_t kMaxPointBytes = std::size_t{1} << 24;

std::optional<Scalar> scalar_of(char type, uint64_t size) {
  if (type == 'F') {
    if (size == 4) return Scalar::f32;
    if (size == 8) return Scalar::f64;
  } else if (type == 'I' || type == 'U') {
    const bool u = type == 'U';
    if (size == 1) return u ? Scalar::u8 : Scalar::i8;
    if (size == 2) return u ? Scalar::u16 : Scalar::i16;
    if (size == 4) return u ? Scalar::u32 : Scalar::i32;
    if (size == 8) return u ? Scalar::u64 : Scalar::i64;
  }
  return std::nullopt;
}

class HeaderParser {
 public:
  HeaderParser(const std::string& path, std::string_view bytes, const std::string& intensity_field,
               io::PcdScratch& scratch)
      : path_(path), bytes_(bytes), intensity_field_(intensity_field), s_(scratch) {}

  /// Parses into the scratch's header, its vectors reused.
  Status parse();

 private:
  Error at_line(std::size_t line, const std::string& what) const {
    return fail(Errc::parse, fmt::format("{}: header line {}: {}", path_, line, what));
  }
  // One unsigned value after a keyword.
  Result<uint64_t> single_count(const std::vector<std::string_view>& words, std::size_t line) const;

  const std::string& path_;
  std::string_view bytes_;
  const std::string& intensity_field_;
  io::PcdScratch& s_;
};

Result<uint64_t> HeaderParser::single_count(const std::vector<std::string_view>& words,
                                            std::size_t line) const {
  if (words.size() != 2)
    return at_line(line,
                   fmt::format("{} needs one value, has {}", shown(words[0]), words.size() - 1));
  auto v = io::parse_count(words[1]);
  if (!v)
    return at_line(line, fmt::format("{} '{}' is not a non-negative integer", shown(words[0]),
                                     shown(words[1])));
  return *v;
}

Status HeaderParser::parse() {
  io::TextCursor cursor(bytes_);
  auto& names = s_.names;
  auto& sizes = s_.sizes;
  auto& types = s_.types;
  auto& counts = s_.counts;
  auto& seen = s_.seen;
  auto& words = s_.words;
  for (auto* list : {&names, &sizes, &types, &counts, &seen}) list->clear();
  std::size_t fields_line = 0, sizes_line = 0, types_line = 0, counts_line = 0;
  std::optional<uint64_t> width, height, points;
  std::size_t width_line = 0, points_line = 0;
  Header& h = s_.header;
  h.points = 0;
  h.point_bytes = 0;
  h.values_per_point = 0;
  h.encoding = PcdEncoding::ascii;
  h.data_start = h.data_line = 0;
  std::string_view line;
  bool have_data = false;
  while (!have_data && cursor.next_line(line)) {
    const std::size_t n = cursor.line();
    io::split_words_into(line, words);
    if (words.empty() || words[0].front() == '#') continue;
    const std::string_view key = words[0];
    for (auto s : seen)
      if (s == key) return at_line(n, fmt::format("{} given twice", shown(key)));
    seen.push_back(key);
    const std::span<const std::string_view> rest(words.data() + 1, words.size() - 1);
    if (key == "VERSION") {
      static constexpr std::string_view known[] = {"0.7", ".7", "0.6", ".6", "0.5", ".5"};
      if (rest.size() != 1 || std::find(std::begin(known), std::end(known), rest[0]) == std::end(known))
        return at_line(n, fmt::format("unsupported VERSION '{}' (supported: 0.5, 0.6, 0.7)",
                                      shown(fmt::format("{}", fmt::join(rest, " ")))));
    } else if (key == "FIELDS") {
      names.assign(rest.begin(), rest.end());
      fields_line = n;
    } else if (key == "SIZE") {
      sizes.assign(rest.begin(), rest.end());
      sizes_line = n;
    } else if (key == "TYPE") {
      types.assign(rest.begin(), rest.end());
      types_line = n;
    } else if (key == "COUNT") {
      counts.assign(rest.begin(), rest.end());
      counts_line = n;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      auto v = single_count(words, n);
      if (!v) return v.error();
      if (key == "WIDTH") {
        width = *v;
        width_line = n;
      } else if (key == "HEIGHT") {
        height = *v;
      } else {
        points = *v;
        points_line = n;
      }
    } else if (key == "VIEWPOINT") {
      if (rest.size() != 7) return at_line(n, fmt::format("VIEWPOINT needs 7 values, has {}", rest.size()));
    } else if (key == "DATA") {
      if (rest.size() != 1) return at_line(n, "DATA needs one of ascii, binary, binary_compressed");
      if (rest[0] == "ascii") h.encoding = PcdEncoding::ascii;
      else if (rest[0] == "binary") h.encoding = PcdEncoding::binary;
      else if (rest[0] == "binary_compressed") h.encoding = PcdEncoding::binary_compressed;
      else
        return at_line(n, fmt::format("unknown DATA '{}' (expected ascii, binary or "
                                      "binary_compressed)", shown(rest[0])));
      have_data = true;
      h.data_start = cursor.pos();
      h.data_line = cursor.next_line_number();
    } else {
      return at_line(n, fmt::format("unknown keyword '{}'", shown(key)));
    }
  }
  if (!have_data)
    return fail(Errc::parse, fmt::format("{}: header ends at byte {} without a DATA line", path_,
                                         bytes_.size()));
  if (fields_line == 0) return fail(Errc::parse, path_ + ": header has no FIELDS line");
  if (names.empty()) return at_line(fields_line, "FIELDS lists no fields");
  if (sizes_line == 0) return fail(Errc::parse, path_ + ": header has no SIZE line");
  if (types_line == 0) return fail(Errc::parse, path_ + ": header has no TYPE line");
  if (!width) return fail(Errc::parse, path_ + ": header has no WIDTH line");
  auto entries = [&](const std::vector<std::string_view>& list, std::size_t l, const char* what) -> Status {
    if (list.size() != names.size())
      return at_line(l, fmt::format("{} has {} entries for {} fields", what, list.size(), names.size()));
    return {};
  };
  LIDARQ_TRY(entries(sizes, sizes_line, "SIZE"));
  LIDARQ_TRY(entries(types, types_line, "TYPE"));
  if (counts_line != 0) LIDARQ_TRY(entries(counts, counts_line, "COUNT"));

  auto& channels = s_.channels;
  auto& field_names = s_.field_names;
  channels.clear();
  // Resized, not cleared: each name's string keeps its storage for the next file.
  field_names.resize(names.size());
  h.fields.resize(names.size());
  for (std::size_t k = 0; k < names.size(); ++k) {
    Field& f = h.fields[k];
    f.name.assign(names[k]);
    f.type = Scalar::f32;
    f.count = 1;
    auto size = io::parse_count(sizes[k]);
    if (!size)
      return at_line(sizes_line, fmt::format("SIZE '{}' of field '{}' is not a number",
                                             shown(sizes[k]), shown(f.name)));
    auto type = types[k].size() == 1 ? scalar_of(types[k][0], *size) : std::nullopt;
    if (!type)
      return at_line(types_line, fmt::format("field '{}' has TYPE {} and SIZE {} (supported: F 4/8, "
                                             "I and U 1/2/4/8)", shown(f.name), shown(types[k]),
                                             shown(sizes[k])));
    f.type = *type;
    if (counts_line != 0) {
      auto c = io::parse_count(counts[k]);
      if (!c || *c == 0 || *c > kMaxCount)
        return at_line(counts_line, fmt::format("COUNT '{}' of field '{}' is not in [1, {}]",
                                                shown(counts[k]), shown(f.name), kMaxCount));
      f.count = *c;
    }
    f.channel = f.name == "_" ? Channel::none : io::channel_of(f.name);
    f.offset = h.point_bytes;
    h.point_bytes += f.bytes();
    h.values_per_point += f.count;
    channels.push_back(f.channel);
    field_names[k].assign(f.name);
  }
  if (h.point_bytes > kMaxPointBytes)
    return at_line(sizes_line, fmt::format("a point record of {} bytes is more than the {} this "
                                           "reader allows", h.point_bytes, kMaxPointBytes));
  if (auto ok = io::pick_intensity(channels, field_names, intensity_field_); !ok)
    return ok.error().with_context(fmt::format("{}: header line {}", path_, fields_line));
  for (std::size_t k = 0; k < channels.size(); ++k) h.fields[k].channel = channels[k];
  if (auto ok = io::check_channels(channels, field_names); !ok)
    return ok.error().with_context(fmt::format("{}: header line {}", path_, fields_line));

  const uint64_t w = *width, hgt = height.value_or(1);
  if (w > kMaxPoints || hgt > kMaxPoints || w * hgt > kMaxPoints)
    return at_line(width_line, fmt::format("WIDTH {} x HEIGHT {} is more than 2^32 points", w, hgt));
  if (points && *points != w * hgt)
    return at_line(points_line, fmt::format("POINTS {} but WIDTH {} x HEIGHT {} = {}", *points, w,
                                            hgt, w * hgt));
  h.points = w * hgt;
  return {};
}

// Binary records, point-major (binary) or field-major (the decompressed binary_compressed).
Status read_records(const Header& h, const char* data, bool field_major, const std::string& path,
                    PointCloud& out) {
  const std::size_t n = h.points;
  const bool has_ring = std::any_of(h.fields.begin(), h.fields.end(),
                                    [](const Field& f) { return f.channel == Channel::ring; });
  const bool has_intensity = std::any_of(h.fields.begin(), h.fields.end(), [](const Field& f) {
    return f.channel == Channel::intensity;
  });
  io::CloudFiller filler(std::move(out), n, has_ring, has_intensity);
  std::size_t block = 0;  // field-major: where this field's values start
  for (const Field& f : h.fields) {
    if (f.channel != Channel::none) {
      const char* base = field_major ? data + block : data + f.offset;
      const std::size_t stride = field_major ? f.bytes() : h.point_bytes;
      for (std::size_t i = 0; i < n; ++i) {
        if (auto ok = filler.put(f.channel, i, base + i * stride, f.type, false); !ok)
          return ok.error().with_context(fmt::format("{}: field '{}'", path, shown(f.name)));
      }
    }
    block += n * f.bytes();
  }
  out = filler.take();
  return {};
}

Status read_ascii(const Header& h, std::string_view bytes, const std::string& path,
                  PointCloud& out) {
  const std::size_t avail = bytes.size() - h.data_start;
  // Every value takes at least one character and one separator.
  if (h.points > (avail / 2 + 1) / h.values_per_point)
    return fail(Errc::parse,
                fmt::format("{}: data truncated: {} bytes from byte {} cannot hold {} points of {} "
                            "values", path, avail, h.data_start, h.points, h.values_per_point));
  const bool has_ring = std::any_of(h.fields.begin(), h.fields.end(),
                                    [](const Field& f) { return f.channel == Channel::ring; });
  const bool has_intensity = std::any_of(h.fields.begin(), h.fields.end(), [](const Field& f) {
    return f.channel == Channel::intensity;
  });
  io::CloudFiller filler(std::move(out), h.points, has_ring, has_intensity);
  io::TextCursor cursor(bytes, h.data_start, h.data_line);
  for (std::size_t i = 0; i < h.points; ++i) {
    for (const Field& f : h.fields) {
      for (std::size_t e = 0; e < f.count; ++e) {
        auto token = cursor.next_token();
        if (token.empty())
          return fail(Errc::parse, fmt::format("{}: data ends at line {} after {} of {} points",
                                               path, cursor.line(), i, h.points));
        auto v = io::parse_number(token);
        if (!v)
          return fail(Errc::parse, fmt::format("{}: line {}: '{}' (field '{}' of point {}) is not a "
                                               "number", path, cursor.line(), shown(token),
                                               shown(f.name), i));
        if (e == 0 && f.channel != Channel::none)
          if (auto ok = filler.put_text(f.channel, i, token, *v); !ok)
            return ok.error().with_context(fmt::format("{}: line {}", path, cursor.line()));
      }
    }
  }
  if (!cursor.at_end())
    return fail(Errc::parse, fmt::format("{}: line {}: more data than POINTS {}", path,
                                         cursor.next_line_number(), h.points));
  out = filler.take();
  return {};
}

}  // namespace

const char* to_string(PcdEncoding encoding) {
  switch (encoding) {
    case PcdEncoding::ascii: return "ascii";
    case PcdEncoding::binary: return "binary";
    case PcdEncoding::binary_compressed: return "binary_compressed";
  }
  return "?";
}

Status read_pcd_into(const std::string& file_path, const std::string& intensity_field,
                     PointCloud& out, ReadBuffers& buffers) {
  auto file = io::read_file_into(file_path, buffers.impl().bytes);
  if (!file) return file.error();
  const std::string_view bytes = *file;
  io::PcdScratch& scratch = buffers.impl().pcd;
  // The path as every message below shows it, copied only when quoting changes it.
  const std::string& path = needs_quoting(file_path)
                                ? (scratch.quoted_path = quote_bytes(file_path))
                                : file_path;
  LIDARQ_TRY(HeaderParser(path, bytes, intensity_field, scratch).parse());
  const Header& h = scratch.header;
  if (h.encoding == PcdEncoding::ascii) return read_ascii(h, bytes, path, out);

  const uint64_t need = h.points * h.point_bytes;  // < 2^32 x 2^20 x 8: no overflow
  const std::size_t avail = bytes.size() - h.data_start;
  if (h.encoding == PcdEncoding::binary) {
    if (need > avail)
      return fail(Errc::parse, fmt::format("{}: data truncated at byte {}: {} points x {} bytes need "
                                           "{} bytes from byte {}", path, bytes.size(), h.points,
                                           h.point_bytes, need, h.data_start));
    return read_records(h, bytes.data() + h.data_start, false, path, out);
  }

  // binary_compressed: uint32 compressed size, uint32 uncompressed size, LZF data.
  if (avail < 8)
    return fail(Errc::parse, fmt::format("{}: data truncated at byte {}: binary_compressed needs an "
                                         "8-byte size header at byte {}", path, bytes.size(),
                                         h.data_start));
  const char* p = bytes.data() + h.data_start;
  const uint32_t packed = io::detail::load_raw<uint32_t>(p, false);
  const uint32_t unpacked = io::detail::load_raw<uint32_t>(p + 4, false);
  if (unpacked != need)
    return fail(Errc::parse, fmt::format("{}: byte {}: uncompressed size {} but {} points x {} bytes "
                                         "need {}", path, h.data_start + 4, unpacked, h.points,
                                         h.point_bytes, need));
  if (need > kMaxUncompressed)
    return fail(Errc::unsupported, fmt::format("{}: {} bytes uncompressed is more than the {} this "
                                               "reader allows", path, need, kMaxUncompressed));
  if (packed > avail - 8)
    return fail(Errc::parse, fmt::format("{}: data truncated at byte {}: compressed size {} needs "
                                         "bytes up to {}", path, bytes.size(), packed,
                                         h.data_start + 8 + uint64_t{packed}));
  // Grown only, so a steady stream decompresses into memory it already has.
  std::vector<char>& raw = scratch.unpacked;
  if (raw.size() < need) raw.resize(need);
  if (need > 0) {
    const unsigned got = lzf_decompress(p + 8, packed, raw.data(), static_cast<unsigned>(need));
    if (got != need)
      return fail(Errc::parse, fmt::format("{}: LZF data at byte {} ({} bytes) is corrupt: it does "
                                           "not decompress to {} bytes", path, h.data_start + 8,
                                           packed, need));
  }
  return read_records(h, raw.data(), true, path, out);
}

Result<PointCloud> read_pcd(const std::string& file_path, const std::string& intensity_field) {
  ReadBuffers buffers;
  PointCloud cloud;
  LIDARQ_TRY(read_pcd_into(file_path, intensity_field, cloud, buffers));
  return cloud;
}

Result<PointCloud> read_pcd(const std::string& path) { return read_pcd(path, std::string()); }

}  // namespace lidarq
