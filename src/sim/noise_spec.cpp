// Noise names and "kind:severity" specs, as the command line spells them.

#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "lidarq/simulate.hpp"

namespace lidarq {

const char* to_string(NoiseKind kind) {
  switch (kind) {
    case NoiseKind::rain905: return "rain905";
    case NoiseKind::rain1550: return "rain1550";
    case NoiseKind::fog: return "fog";
    case NoiseKind::snow: return "snow";
    case NoiseKind::dust: return "dust";
    case NoiseKind::emi: return "emi";
    case NoiseKind::fault: return "fault";
  }
  return "unknown";
}

std::vector<NoiseKind> noise_kinds() {
  return {NoiseKind::rain905, NoiseKind::rain1550, NoiseKind::fog, NoiseKind::snow,
          NoiseKind::dust,    NoiseKind::emi,      NoiseKind::fault};
}

std::optional<NoiseKind> parse_noise_kind(const std::string& name) {
  if (name == "rain") return NoiseKind::rain905;
  for (NoiseKind k : noise_kinds())
    if (name == to_string(k)) return k;
  return std::nullopt;
}

Result<NoiseSpec> parse_noise_spec(const std::string& text) {
  std::vector<std::string> names;
  for (NoiseKind k : noise_kinds()) names.emplace_back(to_string(k));
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    return fail(Errc::invalid_argument,
                fmt::format("noise '{}' must be KIND:SEVERITY, e.g. rain905:0.3", text));
  const auto kind = parse_noise_kind(text.substr(0, colon));
  if (!kind)
    return fail(Errc::invalid_argument,
                fmt::format("unknown noise '{}' (choose from: {})", text.substr(0, colon),
                            fmt::join(names, ", ")));
  const std::string number = text.substr(colon + 1);
  char* end = nullptr;
  const double severity = std::strtod(number.c_str(), &end);
  if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(severity) ||
      severity < 0.0 || severity > 1.0)
    return fail(Errc::invalid_argument,
                fmt::format("noise severity '{}' must be a number in [0, 1]", number));
  return NoiseSpec{*kind, severity};
}

}  // namespace lidarq
