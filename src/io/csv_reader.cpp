// `x,y,z,intensity[,ring]` text, one point per line, and the writer the tests make fixtures with.
//
// Decisions: fields are separated by commas or whitespace (or both, "1, 2"); '#' starts a
// comment, to the end of the line; blank lines are skipped; the first non-comment line may be a
// header of names (no token a number). Every data line has the count of the first, 3 (x y z:
// no intensity field, so the cloud says so and holds 0), 4 or 5.
// "nan" and "inf" are read as values, like the binary formats carry them: projection drops and
// counts such points as invalid rather than the reader refusing the frame. A ring must be a
// finite integer in [0, 65535].

#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/text_cursor.hpp"
#include "lidarq/io.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits one line (comment already removed) into fields. An empty field (",," or a trailing
// comma) is reported as an empty token, so the caller can name it.
std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  bool after_comma = false;  // a comma was seen since the last token
  while (true) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i == line.size()) {
      if (after_comma) out.emplace_back();
      break;
    }
    if (line[i] == ',') {
      if (after_comma || out.empty()) out.emplace_back();
      after_comma = true;
      ++i;
      continue;
    }
    std::size_t start = i;
    while (i < line.size() && !is_space(line[i]) && line[i] != ',') ++i;
    out.push_back(line.substr(start, i - start));
    after_comma = false;
  }
  return out;
}

}  // namespace

Result<PointCloud> read_csv(const std::string& file_path) {
  auto bytes = io::read_file(file_path);
  if (!bytes) return bytes.error();
  const std::string path = quote_bytes(file_path);  // as every message below shows it
  io::TextCursor text(*bytes);

  PointCloud cloud;
  cloud.reserve(bytes->size() / 32);  // a typical line is 30-40 characters
  std::size_t fields = 0;             // of the first data line; 0 until then
  std::size_t first_data_line = 0;
  bool seen_content = false;
  std::vector<double> values;
  std::string_view line;
  while (text.next_line(line)) {
    const std::size_t line_no = text.line();
    if (auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    auto tokens = split_fields(line);
    if (tokens.empty()) continue;
    auto where = [&] { return fmt::format("{}:{}", path, line_no); };

    values.clear();
    std::size_t not_numbers = 0;
    for (auto t : tokens) {
      auto v = io::parse_number(t);
      if (v) values.push_back(*v);
      else ++not_numbers;
    }
    if (!seen_content && not_numbers == tokens.size()) {  // a header line
      seen_content = true;
      continue;
    }
    seen_content = true;
    if (not_numbers != 0) {
      for (std::size_t k = 0; k < tokens.size(); ++k) {
        if (io::parse_number(tokens[k])) continue;
        if (tokens[k].empty())
          return fail(Errc::parse, fmt::format("{}: field {} is empty", where(), k + 1));
        return fail(Errc::parse, fmt::format("{}: field {} '{}' is not a number", where(), k + 1,
                                             quote_bytes(tokens[k], kQuotedBytes)));
      }
    }
    if (fields == 0) {
      if (values.size() < 3 || values.size() > 5)
        return fail(Errc::parse,
                    fmt::format("{}: expected 3, 4 or 5 numbers, got {}", where(), values.size()));
      fields = values.size();
      first_data_line = line_no;
    } else if (values.size() != fields) {
      return fail(Errc::parse, fmt::format("{}: expected {} numbers like line {}, got {}",
                                           where(), fields, first_data_line, values.size()));
    }
    cloud.push_back(static_cast<float>(values[0]), static_cast<float>(values[1]),
                    static_cast<float>(values[2]),
                    fields == 3 ? 0.0f : static_cast<float>(values[3]));
    if (fields == 5) {
      auto ring = io::ring_from_number(values[4]);
      if (!ring) return ring.error().with_context(where());
      cloud.ring.push_back(*ring);
    }
  }
  cloud.has_intensity_field = fields != 3;
  return cloud;
}

Status write_csv(const std::string& path, const PointCloud& cloud) {
  std::string text;
  text.reserve(cloud.size() * 48);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    // {} gives the shortest text that reads back as the same float.
    fmt::format_to(std::back_inserter(text), "{},{},{},{}", cloud.x[i], cloud.y[i], cloud.z[i],
                   cloud.intensity[i]);
    if (cloud.has_ring()) fmt::format_to(std::back_inserter(text), ",{}", cloud.ring[i]);
    text.push_back('\n');
  }
  return io::write_file(path, text);
}

}  // namespace lidarq
