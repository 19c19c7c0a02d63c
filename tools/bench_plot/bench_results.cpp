#include "bench_results.hpp"

#include <charconv>
#include <fstream>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace lidarq::bench_plot {
namespace {

// A whole-string decimal integer, else nullopt (a malformed name must not throw).
std::optional<int> to_int(const std::string& s) {
  int v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, sep);) out.push_back(part);
  return out;
}

double to_ms(double t, const std::string& unit) {
  if (unit == "ns") return t * 1e-6;
  if (unit == "us") return t * 1e-3;
  if (unit == "s") return t * 1e3;
  return t;
}

// Keys of a benchmark entry that are Google Benchmark's own, not counters.
bool is_builtin(const std::string& key) {
  static const char* const keys[] = {"name", "family_index", "per_family_instance_index",
                                     "run_name", "run_type", "repetitions", "repetition_index",
                                     "threads", "iterations", "real_time", "cpu_time",
                                     "time_unit", "label", "error_occurred", "error_message",
                                     "aggregate_name", "aggregate_unit", "skipped"};
  for (const char* k : keys)
    if (key == k) return true;
  return false;
}

}  // namespace

namespace {
// Every entry of a "benchmarks" array into `run`; throws nlohmann::json::exception on a field
// of the wrong type.
void read_entries(const nlohmann::json& benchmarks, Run& run);
}  // namespace

Result<Run> read_run(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io, fmt::format("{}: cannot open", path));
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    return fail(Errc::parse, fmt::format("{}: not JSON: {}", path, e.what()));
  }
  if (!j.contains("benchmarks") || !j["benchmarks"].is_array())
    return fail(Errc::parse, fmt::format("{}: no \"benchmarks\" array (not --benchmark_out JSON?)", path));
  Run run;
  if (j.contains("context") && j["context"].is_object())
    for (auto& [k, v] : j["context"].items())
      run.context[k] = v.is_string() ? v.get<std::string>() : v.dump();
  try {
    read_entries(j["benchmarks"], run);
  } catch (const nlohmann::json::exception& e) {
    // A field of the wrong type ("name": 5): one line naming the file, not an abort.
    return fail(Errc::parse, fmt::format("{}: unexpected benchmark entry: {}", path, e.what()));
  }
  return run;
}

namespace {

void read_entries(const nlohmann::json& benchmarks, Run& run) {
  // With --benchmark_repetitions the run has median aggregates: those are read (their
  // counters are medians too) and the single repetitions skipped.
  bool medians = false;
  for (const auto& b : benchmarks)
    medians |= b.is_object() && b.value("run_type", "") == "aggregate" &&
               b.value("aggregate_name", "") == "median";
  for (const auto& b : benchmarks) {
    if (!b.is_object()) continue;
    const bool median = b.value("run_type", "iteration") == "aggregate" &&
                        b.value("aggregate_name", "") == "median";
    if (medians ? !median : b.value("run_type", "iteration") != "iteration") continue;
    const std::string name = medians ? b.value("run_name", "") : b.value("name", "");
    std::map<std::string, double> counters;
    for (auto& [k, v] : b.items())
      if (!is_builtin(k) && v.is_number()) counters[k] = v.get<double>();
    const double ms = to_ms(b.value("real_time", 0.0), b.value("time_unit", "ns"));
    const auto parts = split(name, '/');
    const std::optional<int> batch = parts.size() >= 6 && parts[0] == "score" &&
                                             parts[5].rfind("batch:", 0) == 0
                                         ? to_int(parts[5].substr(6))
                                         : std::nullopt;
    if (batch) {
      ScoreCase c;
      c.path = parts[1];
      c.sensor = parts[2];
      c.cell = parts[3];
      c.weights = parts[4];
      c.batch = *batch;
      if (parts.size() >= 7 && parts[6].rfind("in-flight:", 0) == 0)
        c.in_flight = to_int(parts[6].substr(10)).value_or(0);
      const auto dims = split(c.cell, 'x');
      if (dims.size() == 2) c.cell_pixels = to_int(dims[0]).value_or(0) * to_int(dims[1]).value_or(0);
      c.counters = counters;
      if (b.value("error_occurred", false)) c.error = b.value("error_message", "error");
      else if (counters.count("frames/s") && counters["frames/s"] > 0) c.frame_ms = 1e3 / counters["frames/s"];
      run.cases.push_back(c);
    } else {
      run.others.push_back({name, ms, counters});
    }
  }
}

}  // namespace

}  // namespace lidarq::bench_plot
