// PLY point clouds. The header is read and checked first (known format, known types, x y z
// present, the vertex count the data can hold); then the elements before `vertex` are skipped
// row by row and the vertex rows read. Nothing the size of the data is allocated before the
// count is known to fit the file.
//
// Decisions: ascii data is read as a stream of numbers (one row per line is not required);
// `comment` and `obj_info` lines are ignored; an unknown header keyword is an error; bytes and
// elements after the vertex element are not read.

#include <algorithm>
#include <optional>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/point_fields.hpp"
#include "io/scalar.hpp"
#include "io/text_cursor.hpp"
#include "lidarq/ply.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

namespace {

using io::Channel;
using io::Scalar;

// A token, a header line or a name from the header, as a message shows it.
std::string shown(std::string_view text) { return quote_bytes(text, kQuotedBytes); }

struct Property {
  std::string name;
  Scalar type = Scalar::f32;       // of the value, or of a list's items
  std::optional<Scalar> list_count;  // set for a list property: the type of its length
  Channel channel = Channel::none;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::size_t line = 0;
  std::vector<Property> properties;
};

struct Header {
  PlyEncoding encoding = PlyEncoding::ascii;
  std::vector<Element> elements;
  std::size_t vertex = 0;  // index of the vertex element
  std::size_t data_start = 0;
  std::size_t data_line = 0;
};

std::optional<Scalar> scalar_named(std::string_view s) {
  static constexpr std::pair<std::string_view, Scalar> kNames[] = {
      {"char", Scalar::i8},     {"int8", Scalar::i8},      {"uchar", Scalar::u8},
      {"uint8", Scalar::u8},    {"short", Scalar::i16},    {"int16", Scalar::i16},
      {"ushort", Scalar::u16},  {"uint16", Scalar::u16},   {"int", Scalar::i32},
      {"int32", Scalar::i32},   {"uint", Scalar::u32},     {"uint32", Scalar::u32},
      {"float", Scalar::f32},   {"float32", Scalar::f32},  {"double", Scalar::f64},
      {"float64", Scalar::f64}};
  for (const auto& [name, type] : kNames)
    if (name == s) return type;
  return std::nullopt;
}

Result<Header> parse_header(const std::string& path, std::string_view bytes,
                            const std::string& intensity_field) {
  auto at_line = [&](std::size_t line, const std::string& what) {
    return fail(Errc::parse, fmt::format("{}: header line {}: {}", path, line, what));
  };
  io::TextCursor cursor(bytes);
  std::string_view line;
  if (!cursor.next_line(line) || line != "ply")
    return at_line(1, "not a PLY file (the first line is not 'ply')");
  Header h;
  bool have_format = false, have_end = false;
  while (!have_end && cursor.next_line(line)) {
    const std::size_t n = cursor.line();
    auto w = io::split_words(line);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "format") {
      if (have_format) return at_line(n, "format given twice");
      if (w.size() != 3 || w[2] != "1.0")
        return at_line(n, fmt::format("bad format line '{}' (expected 'format <encoding> 1.0')",
                                      shown(line)));
      if (w[1] == "ascii") h.encoding = PlyEncoding::ascii;
      else if (w[1] == "binary_little_endian") h.encoding = PlyEncoding::binary_little_endian;
      else if (w[1] == "binary_big_endian") h.encoding = PlyEncoding::binary_big_endian;
      else
        return at_line(n, fmt::format("unknown format '{}' (expected ascii, binary_little_endian "
                                      "or binary_big_endian)", shown(w[1])));
      have_format = true;
    } else if (w[0] == "element") {
      auto count = w.size() == 3 ? io::parse_count(w[2]) : std::nullopt;
      if (!count)
        return at_line(n, fmt::format("bad element line '{}' (expected 'element <name> <count>')",
                                      shown(line)));
      h.elements.push_back(Element{std::string(w[1]), *count, n, {}});
    } else if (w[0] == "property") {
      if (h.elements.empty()) return at_line(n, "property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        auto ct = scalar_named(w[2]);
        auto it = scalar_named(w[3]);
        if (!ct || io::is_float(*ct) || !it)
          return at_line(n, fmt::format("bad list property '{}' (expected 'property list <integer "
                                        "type> <type> <name>')", shown(line)));
        p.list_count = *ct;
        p.type = *it;
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        auto t = scalar_named(w[1]);
        if (!t) return at_line(n, fmt::format("unknown property type '{}'", shown(w[1])));
        p.type = *t;
        p.name = std::string(w[2]);
      } else {
        return at_line(n, fmt::format("bad property line '{}'", shown(line)));
      }
      p.channel = p.list_count ? Channel::none : io::channel_of(p.name);
      h.elements.back().properties.push_back(std::move(p));
    } else if (w[0] == "end_header") {
      have_end = true;
    } else {
      return at_line(n, fmt::format("unknown keyword '{}'", shown(w[0])));
    }
  }
  if (!have_end)
    return fail(Errc::parse, fmt::format("{}: header ends at byte {} without end_header", path,
                                         bytes.size()));
  if (!have_format) return fail(Errc::parse, path + ": header has no format line");
  h.data_start = cursor.pos();
  h.data_line = cursor.next_line_number();
  auto vertex = std::find_if(h.elements.begin(), h.elements.end(),
                             [](const Element& e) { return e.name == "vertex"; });
  if (vertex == h.elements.end()) return fail(Errc::parse, path + ": header has no 'element vertex'");
  h.vertex = static_cast<std::size_t>(vertex - h.elements.begin());
  std::vector<Channel> channels;
  std::vector<std::string> names;
  for (const auto& p : vertex->properties) {
    channels.push_back(p.channel);
    names.push_back(p.name);
  }
  if (auto ok = io::pick_intensity(channels, names, intensity_field); !ok)
    return ok.error().with_context(fmt::format("{}: header line {}: element vertex", path, vertex->line));
  for (std::size_t k = 0; k < channels.size(); ++k) vertex->properties[k].channel = channels[k];
  if (auto ok = io::check_channels(channels, names); !ok)
    return ok.error().with_context(fmt::format("{}: header line {}: element vertex", path, vertex->line));
  return h;
}

bool has_intensity(const Element& e) {
  return std::any_of(e.properties.begin(), e.properties.end(),
                     [](const Property& p) { return p.channel == Channel::intensity; });
}

bool has_ring(const Element& e) {
  return std::any_of(e.properties.begin(), e.properties.end(),
                     [](const Property& p) { return p.channel == Channel::ring; });
}

// Binary rows. `on_value(k, p)` sees each scalar property k's bytes; lists are stepped over.
class BinaryRows {
 public:
  BinaryRows(const std::string& path, std::string_view bytes, std::size_t pos, bool swap)
      : path_(path), bytes_(bytes), pos_(pos), swap_(swap) {}

  template <class OnValue>
  Status row(const Element& e, uint64_t index, OnValue on_value) {
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const Property& p = e.properties[k];
      uint64_t items = 1;
      if (p.list_count) {
        LIDARQ_TRY(need(io::size_of(*p.list_count), e, index));
        const double c = io::load_double(bytes_.data() + pos_, *p.list_count, swap_);
        if (c < 0)
          return fail(Errc::parse, fmt::format("{}: byte {}: {} {} has a list of {} items", path_,
                                               pos_, shown(e.name), index, c));
        pos_ += io::size_of(*p.list_count);
        items = static_cast<uint64_t>(c);
        if (items > (bytes_.size() - pos_) / io::size_of(p.type))
          return truncated(items * io::size_of(p.type), e, index);
        pos_ += items * io::size_of(p.type);
        continue;
      }
      LIDARQ_TRY(need(io::size_of(p.type), e, index));
      LIDARQ_TRY(on_value(k, bytes_.data() + pos_));
      pos_ += io::size_of(p.type);
    }
    return {};
  }

  std::size_t pos() const { return pos_; }
  void skip(std::size_t n) { pos_ += n; }
  bool swap() const { return swap_; }

  Error truncated(uint64_t bytes, const Element& e, uint64_t index) const {
    return fail(Errc::parse, fmt::format("{}: data truncated at byte {}: {} {} of {} needs {} more "
                                         "bytes", path_, bytes_.size(), shown(e.name), index,
                                         e.count, bytes));
  }

 private:
  Status need(std::size_t n, const Element& e, uint64_t index) const {
    if (n > bytes_.size() - pos_) return truncated(n, e, index);
    return {};
  }

  const std::string& path_;
  std::string_view bytes_;
  std::size_t pos_;
  bool swap_;
};

// The fewest bytes (binary) or tokens (ascii) a row of `e` can take: lists may be empty.
uint64_t min_row(const Element& e, bool binary) {
  uint64_t n = 0;
  for (const auto& p : e.properties)
    n += binary ? io::size_of(p.list_count ? *p.list_count : p.type) : 1;
  return n;
}

Result<PointCloud> read_binary(const Header& h, std::string_view bytes, const std::string& path) {
  BinaryRows rows(path, bytes, h.data_start, h.encoding == PlyEncoding::binary_big_endian);
  auto ignore = [](std::size_t, const char*) { return Status{}; };
  for (std::size_t k = 0; k < h.vertex; ++k) {
    const Element& e = h.elements[k];
    const bool fixed = std::none_of(e.properties.begin(), e.properties.end(),
                                    [](const Property& p) { return p.list_count.has_value(); });
    const uint64_t size = min_row(e, true);
    if (fixed) {  // one step; rows with lists are walked one by one
      if (size != 0 && e.count > (bytes.size() - rows.pos()) / size)
        return rows.truncated(e.count * size, e, 0);
      rows.skip(e.count * size);
      continue;
    }
    for (uint64_t i = 0; i < e.count; ++i) LIDARQ_TRY(rows.row(e, i, ignore));
  }
  const Element& v = h.elements[h.vertex];
  const uint64_t size = min_row(v, true);
  if (v.count > (bytes.size() - rows.pos()) / size)
    return fail(Errc::parse, fmt::format("{}: data truncated at byte {}: {} vertices x at least {} "
                                         "bytes need {} bytes from byte {}", path, bytes.size(),
                                         v.count, size, v.count * size, rows.pos()));
  io::CloudFiller filler(v.count, has_ring(v), has_intensity(v));
  for (uint64_t i = 0; i < v.count; ++i) {
    auto put = [&](std::size_t k, const char* p) -> Status {
      const Property& prop = v.properties[k];
      if (prop.channel == Channel::none) return {};
      if (auto ok = filler.put(prop.channel, i, p, prop.type, rows.swap()); !ok)
        return ok.error().with_context(fmt::format("{}: property '{}'", path, shown(prop.name)));
      return {};
    };
    LIDARQ_TRY(rows.row(v, i, put));
  }
  return filler.take();
}

Result<PointCloud> read_ascii(const Header& h, std::string_view bytes, const std::string& path) {
  io::TextCursor text(bytes, h.data_start, h.data_line);
  // One ascii row; `on_value(k, token, v)` sees each scalar property's text and value.
  auto row = [&](const Element& e, uint64_t index, auto on_value) -> Status {
    std::string_view token;
    auto number = [&](const Property& p) -> Result<double> {
      token = text.next_token();
      if (token.empty())
        return fail(Errc::parse, fmt::format("{}: data ends at line {} in {} {} of {}", path,
                                             text.line(), shown(e.name), index, e.count));
      auto v = io::parse_number(token);
      if (!v)
        return fail(Errc::parse, fmt::format("{}: line {}: '{}' ({} {}, property '{}') is not a "
                                             "number", path, text.line(), shown(token),
                                             shown(e.name), index, shown(p.name)));
      return *v;
    };
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const Property& p = e.properties[k];
      auto v = number(p);
      if (!v) return v.error();
      if (!p.list_count) {
        LIDARQ_TRY(on_value(k, token, *v));
        continue;
      }
      if (!(*v >= 0) || *v != static_cast<double>(static_cast<uint64_t>(*v)))
        return fail(Errc::parse, fmt::format("{}: line {}: list length {} of {} {} is not a count",
                                             path, text.line(), *v, shown(e.name), index));
      for (uint64_t j = 0; j < static_cast<uint64_t>(*v); ++j) {
        auto item = number(p);
        if (!item) return item.error();
      }
    }
    return {};
  };
  auto ignore = [](std::size_t, std::string_view, double) { return Status{}; };
  for (std::size_t k = 0; k < h.vertex; ++k) {
    // Rows without properties hold no text: walking 2^64 of them would only spin.
    if (h.elements[k].properties.empty()) continue;
    for (uint64_t i = 0; i < h.elements[k].count; ++i) LIDARQ_TRY(row(h.elements[k], i, ignore));
  }

  const Element& v = h.elements[h.vertex];
  // Every value takes at least one character and one separator.
  if (v.count > (text.remaining() / 2 + 1) / min_row(v, false))
    return fail(Errc::parse, fmt::format("{}: data truncated: {} bytes from byte {} cannot hold {} "
                                         "vertices of {} values", path, text.remaining(),
                                         text.pos(), v.count, min_row(v, false)));
  io::CloudFiller filler(v.count, has_ring(v), has_intensity(v));
  for (uint64_t i = 0; i < v.count; ++i) {
    auto put = [&](std::size_t k, std::string_view token, double value) -> Status {
      const Property& prop = v.properties[k];
      if (prop.channel == Channel::none) return {};
      if (auto ok = filler.put_text(prop.channel, i, token, value); !ok)
        return ok.error().with_context(fmt::format("{}: line {}", path, text.line()));
      return {};
    };
    LIDARQ_TRY(row(v, i, put));
  }
  return filler.take();
}

}  // namespace

const char* to_string(PlyEncoding encoding) {
  switch (encoding) {
    case PlyEncoding::ascii: return "ascii";
    case PlyEncoding::binary_little_endian: return "binary_little_endian";
    case PlyEncoding::binary_big_endian: return "binary_big_endian";
  }
  return "?";
}

Result<PointCloud> read_ply(const std::string& file_path, const std::string& intensity_field) {
  auto file = io::read_file(file_path);
  if (!file) return file.error();
  const std::string_view bytes = *file;
  const std::string path = quote_bytes(file_path);  // as every message below shows it
  auto header = parse_header(path, bytes, intensity_field);
  if (!header) return header.error();
  if (header->encoding == PlyEncoding::ascii) return read_ascii(*header, bytes, path);
  return read_binary(*header, bytes, path);
}

Result<PointCloud> read_ply(const std::string& path) { return read_ply(path, std::string()); }

}  // namespace lidarq
