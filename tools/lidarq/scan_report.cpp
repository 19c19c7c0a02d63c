#include "scan_report.hpp"

#include <algorithm>
#include <iterator>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lidarq/calibration.hpp"

namespace lidarq::cli {

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

// A field of a record as CSV text: numbers with round-trip precision, strings as they are.
std::string field(const Json& record, const char* key) {
  auto it = record.find(key);
  if (it == record.end() || it->is_null()) return "";
  if (it->is_string()) return csv_field(it->get<std::string>());
  return it->dump();
}

bool has_score(const Json& r) {
  return r.value("status", "") == "ok" && r.contains("score") && r["score"].is_number();
}

// "levels": {"OK", "WARN", "ERROR", "STALE"} and "anomalous": the verdicts' counts, when the
// records have verdicts (a threshold was known).
void add_level_counts(Json& summary, const std::vector<Json>& records) {
  int levels[4] = {0, 0, 0, 0};
  int anomalous = 0;
  bool any = false;
  for (const auto& r : records) {
    auto it = r.find("level");
    if (it == r.end() || !it->is_number_integer()) continue;
    const int l = it->get<int>();
    if (l < 0 || l > 3) continue;
    any = true;
    ++levels[l];
    anomalous += r.contains("anomalous") && r["anomalous"].is_boolean() && r["anomalous"].get<bool>();
  }
  if (!any) return;
  Json counts = Json::object();
  for (int l = 0; l < 4; ++l) counts[to_string(static_cast<DiagnosticLevel>(l))] = levels[l];
  summary["levels"] = std::move(counts);
  summary["anomalous"] = anomalous;
}

}  // namespace

std::vector<Json> by_index(std::vector<Json> records) {
  std::stable_sort(records.begin(), records.end(), [](const Json& a, const Json& b) {
    return a.value("index", 0) < b.value("index", 0);
  });
  return records;
}

Json summarize(const std::vector<Json>& records, std::optional<double> threshold) {
  Json s;
  s["frames"] = records.size();
  Json status = Json::object(), backends = Json::object();
  for (const auto& r : records) {
    const std::string st = r.value("status", "?");
    status[st] = status.value(st, 0) + 1;
    if (r.contains("backend")) {
      const std::string b = r.value("backend", "?");
      backends[b] = backends.value(b, 0) + 1;
    }
  }
  s["status"] = std::move(status);
  s["backends"] = std::move(backends);
  add_level_counts(s, records);
  if (threshold) {
    s["threshold"] = *threshold;
    Json below = Json::array();
    for (const auto& r : records)
      if (has_score(r) && r["score"].get<double>() < *threshold) {
        Json b;
        b["index"] = r.value("index", 0);
        b["source"] = r["source"];
        b["score"] = r["score"];
        if (r.contains("timestamp")) b["timestamp"] = r["timestamp"];
        below.push_back(std::move(b));
      }
    s["below_threshold"] = std::move(below);
  }
  return s;
}

std::string summary_text(const Json& s) {
  std::vector<std::string> counts;
  for (const auto& [name, n] : s["status"].items()) counts.push_back(fmt::format("{} {}", name, n.get<int>()));
  std::string out = fmt::format("lidarq: scan: {} frames: {}\n", s["frames"].get<std::size_t>(),
                                fmt::join(counts, ", "));
  if (s.contains("levels")) {
    std::vector<std::string> levels;
    for (const auto& [name, n] : s["levels"].items()) levels.push_back(fmt::format("{} {}", n.get<int>(), name));
    out += fmt::format("lidarq: scan: levels: {}; {} anomalous\n", fmt::join(levels, ", "),
                       s["anomalous"].get<int>());
  }
  if (s.contains("threshold")) {
    const auto& below = s["below_threshold"];
    out += fmt::format("lidarq: scan: {} frames score below {}", below.size(),
                       s["threshold"].get<double>());
    out += below.empty() ? "\n" : ":\n";
    for (const auto& b : below)
      out += fmt::format("  {:>6}  {:.4f}  {}\n", b["index"].get<int>(), b["score"].get<double>(),
                         b["source"].get<std::string>());
  }
  return out;
}

std::string records_csv(const std::vector<Json>& records) {
  static constexpr const char* kColumns[] = {"index",   "timestamp",      "source",    "status",
                                             "score",   "cells_occupied", "points_in",
                                             "points_used", "backend",    "device",    "error"};
  std::string out = fmt::format("{}\n", fmt::join(kColumns, ","));
  for (const auto& r : records) {
    for (std::size_t i = 0; i < std::size(kColumns); ++i) out += (i ? "," : "") + field(r, kColumns[i]);
    out += '\n';
  }
  return out;
}

plot::LinePlot timeline(const std::vector<Json>& records, std::optional<double> threshold,
                        const std::string& title) {
  const bool timed = !records.empty() && std::all_of(records.begin(), records.end(), [](const Json& r) {
    return r.contains("timestamp") && r["timestamp"].is_number();
  });
  const double t0 = timed ? records.front()["timestamp"].get<double>() : 0;
  plot::LinePlot p;
  p.title = title;
  p.x_label = timed ? "time since the first frame, s" : "frame index";
  p.y_label = "score (lower = more anomalous)";
  const plot::Rgb blue{31, 119, 180}, red{214, 39, 40};
  // One series per run of scored frames: an error or no-return frame is a gap, not a line
  // bridging it as if the frames around it were all there was.
  std::vector<plot::Series> runs(1);
  plot::Series anomalous{"below threshold", {}, {}, red, true};
  double lo = kTimelineYMin, hi = kTimelineYMax;
  for (const auto& r : records) {
    const double x = timed ? r["timestamp"].get<double>() - t0 : r.value("index", 0);
    if (!has_score(r)) {
      if (!runs.back().x.empty()) runs.emplace_back();
      continue;
    }
    const double y = r["score"].get<double>();
    runs.back().x.push_back(x);
    runs.back().y.push_back(y);
    lo = std::min(lo, y);
    hi = std::max(hi, y);
    const bool flagged = r.contains("anomalous") ? r["anomalous"] == true : threshold && y < *threshold;
    if (flagged) {
      anomalous.x.push_back(x);
      anomalous.y.push_back(y);
    }
  }
  if (runs.back().x.empty() && runs.size() > 1) runs.pop_back();
  for (std::size_t k = 0; k < runs.size(); ++k) {
    runs[k].label = k == 0 ? "score" : "";
    runs[k].color = blue;
    runs[k].markers = runs[k].x.size() == 1;  // a lone frame has no line to draw
    p.series.push_back(std::move(runs[k]));
  }
  if (!anomalous.x.empty()) p.series.push_back(std::move(anomalous));
  // The same y range for every timeline, so two runs' plots compare at a glance; widened only
  // to keep a score outside it in view.
  p.y_min = lo;
  p.y_max = hi;
  if (threshold) p.hlines.push_back({*threshold, fmt::format("threshold {}", *threshold), red});
  return p;
}

}  // namespace lidarq::cli
