// --elevations FILE: beam angles in degrees, one per line, for a sensor without a preset.

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/text_cursor.hpp"
#include "lidarq/quote_bytes.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq {

Result<std::vector<double>> read_elevation_table(const std::string& file_path) {
  auto bytes = io::read_file(file_path);
  if (!bytes) return bytes.error();
  const std::string path = quote_bytes(file_path);  // as every message below shows it
  io::TextCursor text(*bytes);
  std::vector<double> angles;
  std::vector<std::size_t> lines;
  std::string_view line;
  while (text.next_line(line)) {
    if (auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    auto words = io::split_words(line);
    if (words.empty()) continue;
    const std::size_t n = text.line();
    if (words.size() != 1)
      return fail(Errc::parse, fmt::format("{}:{}: expected one angle, got {} values", path, n,
                                           words.size()));
    auto v = io::parse_number(words[0]);
    if (!v || !std::isfinite(*v))
      return fail(Errc::parse, fmt::format("{}:{}: '{}' is not a finite number", path, n,
                                           quote_bytes(words[0], kQuotedBytes)));
    if (*v < -90.0 || *v > 90.0)
      return fail(Errc::parse, fmt::format("{}:{}: elevation {} is outside [-90, 90] degrees", path,
                                           n, *v));
    angles.push_back(*v);
    lines.push_back(n);
  }
  if (angles.size() < 2)
    return fail(Errc::parse, fmt::format("{}: {} elevations; a table needs at least 2", path,
                                         angles.size()));
  std::vector<std::size_t> order(angles.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return angles[a] > angles[b]; });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (angles[order[k]] == angles[order[k - 1]])
      return fail(Errc::parse, fmt::format("{}:{}: elevation {} repeats line {}", path,
                                           lines[std::max(order[k], order[k - 1])], angles[order[k]],
                                           lines[std::min(order[k], order[k - 1])]));
  std::vector<double> sorted;
  for (std::size_t k : order) sorted.push_back(angles[k]);
  return sorted;
}

}  // namespace lidarq
