#include "scan_record.hpp"

#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lidarq/frame_setup.hpp"

namespace lidarq::cli {

Json sequence_record(const ScanInput& input, const Json& body) {
  Json r;
  r["source"] = input.path;
  r["index"] = input.index;
  if (input.timestamp) r["timestamp"] = *input.timestamp;
  for (const auto& [key, value] : body.items())
    if (key != "source") r[key] = value;
  return r;
}

std::string setup_differences(const Json& there, const Json& here) {
  std::vector<std::string> differ;
  for (const auto& [key, now] : here.items()) {
    const Json old = there.contains(key) ? there[key] : Json("(absent)");
    if (old != now) differ.push_back(fmt::format("{} {} there, {} here", key, old.dump(), now.dump()));
  }
  for (const auto& [key, old] : there.items())
    if (!here.contains(key)) differ.push_back(fmt::format("{} {} there, absent here", key, old.dump()));
  return fmt::format("{}", fmt::join(differ, "; "));
}

ScanJournal::Check same_setup(const std::string& path, const Json& setup) {
  return [path, setup](const std::vector<Json>& records) -> Status {
    for (std::size_t i = 0; i < records.size(); ++i) {
      const Json& r = records[i];
      if (!r.contains("setup") || !r["setup"].is_object())
        return fail(Errc::invalid_argument,
                    fmt::format("{}: line {}: the record has no \"setup\" (written by a lidarq "
                                "older than {}?), so its settings cannot be checked; not "
                                "resuming into it (the file is untouched): --force starts "
                                "again, or choose another --output",
                                path, i + 1, lidarq_version()));
      if (r["setup"] == setup) continue;
      return fail(Errc::invalid_argument,
                  fmt::format("{}: line {}: made with other settings ({}); not resuming into it "
                              "(the file is untouched): resume with the same options, or "
                              "--force to start again",
                              path, i + 1, setup_differences(r["setup"], setup)));
    }
    return {};
  };
}

}  // namespace lidarq::cli
