#pragma once
// Google Benchmark's JSON output (--benchmark_out=x.json) read back as lidarq_bench's cases:
// score/<path>/<sensor>/<cell>/<weights>/batch:<B> split into their parts.

#include <map>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::bench_plot {

/// One score/... case of a run.
struct ScoreCase {
  std::string path, sensor, cell, weights;
  int batch = 0;
  int in_flight = 1;     // frames in flight through start/collect (".../in-flight:N")
  int cell_pixels = 0;   // a * b
  double frame_ms = 0;   // wall clock per frame (1 / frames/s)
  std::map<std::string, double> counters;
  std::string error;     // non-empty when the case was skipped with an error
};

/// Every other entry (limit/sgemm, vulkan/<i>/...), by name: its real time in ms and counters.
struct OtherCase {
  std::string name;
  double ms = 0;
  std::map<std::string, double> counters;
};

struct Run {
  std::vector<ScoreCase> cases;
  std::vector<OtherCase> others;
  std::map<std::string, std::string> context;  // host_name, num_cpus, sgemm_gflops, ...
};

/// Reads one --benchmark_out JSON file.
Result<Run> read_run(const std::string& path);

}  // namespace lidarq::bench_plot
