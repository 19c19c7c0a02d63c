#include "scan_shard.hpp"

#include <charconv>

#include <fmt/format.h>

namespace lidarq::cli {

Result<Shard> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  Shard s;
  auto number = [](std::string_view part, int& out) {
    auto [end, err] = std::from_chars(part.data(), part.data() + part.size(), out);
    return err == std::errc{} && end == part.data() + part.size() && !part.empty();
  };
  const std::string_view all(text);
  if (slash == std::string::npos || !number(all.substr(0, slash), s.index) ||
      !number(all.substr(slash + 1), s.count) || s.count < 1 || s.index < 0 || s.index >= s.count)
    return fail(Errc::invalid_argument,
                fmt::format("--shard '{}' is not I/N with 0 <= I < N (e.g. 0/4 ... 3/4)", text));
  return s;
}

std::vector<ScanInput> shard_of(const std::vector<ScanInput>& sequence, Shard shard) {
  std::vector<ScanInput> out;
  for (std::size_t i = static_cast<std::size_t>(shard.index); i < sequence.size();
       i += static_cast<std::size_t>(shard.count))
    out.push_back(sequence[i]);
  return out;
}

}  // namespace lidarq::cli
