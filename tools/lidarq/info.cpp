// `lidarq info FILE...`: what an input holds, from FrameSource::summary_json: for a bag its
// topics, types, message counts and time range; for a capture what its reader says; for a
// plain frame file its kind. Text by default (the summary's members, arrays of objects as a
// table), or the summary itself as one JSON line per file with --json.

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "lidarq/frame_source.hpp"
#include "record.hpp"

namespace lidarq::cli {

namespace {

struct InfoOptions {
  std::vector<std::string> paths;
  BagOptions bag;
  bool json = false;
};

/// "start_ns" is shown as "start", its nanoseconds as seconds with all nine digits.
std::string key_text(const std::string& key) {
  return key.size() > 3 && key.ends_with("_ns") ? key.substr(0, key.size() - 3) : key;
}

std::string scalar_text(const Json& v, const std::string& key = "") {
  if (key.ends_with("_ns") && v.is_number_integer()) {
    const auto ns = v.get<int64_t>();
    return fmt::format("{}{}.{:09d}", ns < 0 ? "-" : "", std::abs(ns) / 1000000000,
                       std::abs(ns) % 1000000000);
  }
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "-";
  if (v.is_array()) {
    std::string out;
    for (const auto& e : v) out += (out.empty() ? "" : ", ") + scalar_text(e);
    return out.empty() ? "-" : out;
  }
  return v.dump();
}

bool is_table(const Json& v) {
  return v.is_array() && !v.empty() &&
         std::all_of(v.begin(), v.end(), [](const Json& e) { return e.is_object(); });
}

/// Rows of objects as aligned columns, named by the first row's keys.
void print_table(const std::string& name, const Json& rows) {
  std::vector<std::string> keys, header;
  for (const auto& [k, v] : rows.front().items()) {
    keys.push_back(k);
    header.push_back(key_text(k));
  }
  std::vector<std::vector<std::string>> cells{header};
  for (const auto& r : rows) {
    std::vector<std::string> line;
    for (const auto& k : keys) line.push_back(r.contains(k) ? scalar_text(r[k], k) : "-");
    cells.push_back(std::move(line));
  }
  std::vector<std::size_t> width(keys.size(), 0);
  for (const auto& line : cells)
    for (std::size_t i = 0; i < line.size(); ++i) width[i] = std::max(width[i], line[i].size());
  std::cout << "  " << name << ":\n";
  for (const auto& line : cells) {
    std::string text = "   ";
    for (std::size_t i = 0; i < line.size(); ++i)
      text += fmt::format(" {:<{}}", line[i], i + 1 == line.size() ? 0 : width[i]);
    std::cout << text << '\n';
  }
}

void print_text(const std::string& path, const Json& summary) {
  std::cout << quote_bytes(path) << ":\n";
  for (const auto& [k, v] : summary.items())
    if (!is_table(v)) std::cout << "  " << key_text(k) << ": " << scalar_text(v, k) << '\n';
  for (const auto& [k, v] : summary.items())
    if (is_table(v)) print_table(k, v);
}

int run_info(const InfoOptions& o) {
  int code = kExitOk;
  SourceOptions options;
  options.bag = o.bag;
  options.bag.summary_only = true;  // info lists every topic, picked or not
  for (const auto& path : o.paths) {
    auto source = open_frame_source(path, default_frame_setup(), options);
    Result<std::string> summary = source ? (*source)->summary_json() : source.error();
    if (!summary) {
      code = failed(summary.error().message);
      continue;
    }
    if (o.json) {
      std::cout << *summary << '\n';
      continue;
    }
    Json parsed = Json::parse(*summary, nullptr, false);
    if (parsed.is_discarded() || !parsed.is_object()) {
      code = failed(quote_bytes(path) + ": the source's summary is not a JSON object");
      continue;
    }
    print_text(path, parsed);
  }
  return code;
}

}  // namespace

Command add_info_command(CLI::App& parent) {
  auto opts = std::make_shared<InfoOptions>();
  CLI::App* app = parent.add_subcommand(
      "info", "What an input holds: a bag's topics, types, message counts and time range; a "
              "capture's sensors and frames; a frame file's kind");
  app->add_option("FILE", opts->paths, "Bags (.bag, .mcap, .db3, rosbag2 folders), captures, "
                                       "frame files")
      ->required();
  app->add_option("--topic", opts->bag.topic, "The PointCloud2 topic the summary names as read");
  app->add_flag("--json", opts->json, "One JSON object per file instead of text");
  return Command{app, [opts] { return run_info(*opts); }};
}

}  // namespace lidarq::cli
