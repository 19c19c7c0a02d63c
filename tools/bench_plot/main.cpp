// lidarq-bench-plot: turns lidarq_bench's JSON output (--benchmark_out=x.json) into the tables
// and pictures of bench/RESULTS.md: a markdown table of every case with one column per path,
// the cost of a frame against the cell size (os128, batch 1) and against the frame size (8x64).
// Several JSON files (one per machine) merge into one comparison table.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bench_results.hpp"
#include "lidarq/plot.hpp"

namespace lidarq::bench_plot {
namespace {

const plot::Rgb kColors[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},
                             {214, 39, 40},  {148, 103, 189}, {140, 86, 75}};

// Frame pixels of the suite's sensors (bench/bench_frames.cpp).
int sensor_pixels(const std::string& s) {
  if (s == "vlp16") return 16 * 1800;
  if (s == "hdl32") return 32 * 2048;
  if (s == "hdl64") return 64 * 2048;
  if (s == "os128") return 128 * 2048;
  return 0;
}

struct Labelled {
  std::string tag;  // "" for a single run, else the file's label
  Run run;
};

std::string cell_text(const ScoreCase& c) {
  if (!c.error.empty()) return "skipped";
  std::string s = fmt::format("{:.3g}", c.frame_ms);
  if (auto it = c.counters.find("cpu_ms/frame"); it != c.counters.end())
    s += fmt::format(" ({:.3g})", it->second);
  return s;
}

// Rows: sensor/cell/weights/batch; columns: every path of every run.
std::string table(const std::vector<Labelled>& runs) {
  std::vector<std::string> columns;
  std::map<std::string, std::map<std::string, std::string>> rows;  // row -> column -> text
  for (const Labelled& r : runs)
    for (const ScoreCase& c : r.run.cases) {
      const std::string column = r.tag.empty() ? c.path : r.tag + " " + c.path;
      if (std::find(columns.begin(), columns.end(), column) == columns.end()) columns.push_back(column);
      rows[fmt::format("{}/{}/{}/batch:{}{}", c.sensor, c.cell, c.weights, c.batch,
                       c.in_flight > 1 ? fmt::format("/in-flight:{}", c.in_flight) : "")][column] =
          cell_text(c);
    }
  std::string out = "| case | " + fmt::format("{}", fmt::join(columns, " | ")) + " |\n|---|";
  for (std::size_t i = 0; i < columns.size(); ++i) out += "---:|";
  out += "\n";
  for (const auto& [row, values] : rows) {
    out += "| " + row + " |";
    for (const std::string& c : columns) {
      auto it = values.find(c);
      out += " " + (it == values.end() ? std::string("—") : it->second) + " |";
    }
    out += "\n";
  }
  out += "\nms per frame, wall clock (in brackets: CPU ms per frame over every thread of the process).\n";
  for (const Labelled& r : runs)
    for (const OtherCase& o : r.run.others) {
      std::string counters;
      for (const auto& [k, v] : o.counters) counters += fmt::format(", {} {:.4g}", k, v);
      out += fmt::format("\n- {}{}: {:.4g} ms{}", r.tag.empty() ? "" : r.tag + " ", o.name, o.ms, counters);
    }
  return out + "\n";
}

// What the plots put on y: the wall clock, or the CPU time of every thread (steadier on a
// shared machine).
enum class YAxis { wall, cpu };

double y_of(const ScoreCase& c, YAxis y) {
  if (y == YAxis::wall) return c.frame_ms;
  auto it = c.counters.find("cpu_ms/frame");
  return it == c.counters.end() ? 0.0 : it->second;
}

// One series per path: x from `x_of`, for the cases `keep` selects.
template <class Keep, class X>
std::vector<plot::Series> series(const Run& run, YAxis y, Keep keep, X x_of) {
  std::map<std::string, std::vector<std::pair<double, double>>> points;
  for (const ScoreCase& c : run.cases)
    if (c.error.empty() && y_of(c, y) > 0 && keep(c)) points[c.path].push_back({x_of(c), y_of(c, y)});
  std::vector<plot::Series> out;
  for (auto& [path, p] : points) {
    std::sort(p.begin(), p.end());
    plot::Series s;
    s.label = path;
    s.markers = p.size() < 3;  // a line through two points says little
    for (auto [x, y] : p) {
      s.x.push_back(x);
      s.y.push_back(y);
    }
    s.color = kColors[out.size() % std::size(kColors)];
    out.push_back(s);
  }
  return out;
}

// A log-log plot of ms per frame against `x_label`.
plot::LinePlot cost_plot(const std::string& title, const std::string& x_label, YAxis y) {
  plot::LinePlot p;
  p.title = title;
  p.x_label = x_label;
  p.y_label = y == YAxis::wall ? "ms per frame (wall clock)" : "CPU ms per frame (all threads)";
  p.log_x = p.log_y = true;
  return p;
}

// Writes the plots whose names `which` holds ("cells", "frames").
Status plots(const Run& run, const std::string& dir, YAxis y, const std::set<std::string>& which) {
  plot::LinePlot cells = cost_plot("os128 (128x2048), inverse-square, batch 1: cost of a frame vs cell size",
                                   "pixels per cell (a x b)", y);
  cells.series = series(
      run, y, [](const ScoreCase& c) { return c.sensor == "os128" && c.batch == 1 && c.in_flight == 1 && c.weights == "inverse-square"; },
      [](const ScoreCase& c) { return static_cast<double>(c.cell_pixels); });
  if (which.count("cells")) LIDARQ_TRY(plot::write_plot(dir + "/bench_cell_cost.png", cells));

  plot::LinePlot frames = cost_plot("8x64 cells, inverse-square, batch 1: cost of a frame vs frame size",
                                    "pixels per frame", y);
  frames.series = series(
      run, y,
      [](const ScoreCase& c) { return c.cell == "8x64" && c.batch == 1 && c.in_flight == 1 && c.weights == "inverse-square"; },
      [](const ScoreCase& c) { return static_cast<double>(sensor_pixels(c.sensor)); });
  if (which.count("frames")) return plot::write_plot(dir + "/bench_frame_cost.png", frames);
  return {};
}

}  // namespace
}  // namespace lidarq::bench_plot

int main(int argc, char** argv) {
  using namespace lidarq::bench_plot;
  CLI::App app{"Tables and plots from lidarq_bench --benchmark_out JSON files"};
  std::vector<std::string> inputs;
  std::string images, table_path;
  std::vector<std::string> which = {"cells", "frames"};
  bool cpu_time = false;
  app.add_option("json", inputs, "benchmark JSON files; several: one comparison table, labelled by file name")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--images", images, "write bench_cell_cost.png and bench_frame_cost.png here (first file)");
  app.add_option("--plots", which, "which plots --images writes: cells, frames")
      ->check(CLI::IsMember({"cells", "frames"}));
  app.add_flag("--cpu-time", cpu_time, "plot CPU ms per frame (all threads) instead of the wall clock");
  app.add_option("--table", table_path, "write the markdown table here (default: stdout)");
  CLI11_PARSE(app, argc, argv);

  std::vector<Labelled> runs;
  for (const std::string& in : inputs) {
    auto run = read_run(in);
    if (!run) {
      std::fprintf(stderr, "lidarq-bench-plot: %s\n", run.error().message.c_str());
      return 1;
    }
    const std::string tag = inputs.size() > 1 ? std::filesystem::path(in).stem().string() : "";
    runs.push_back({tag, std::move(run).value()});
  }
  const std::string md = table(runs);
  if (table_path.empty()) {
    std::fputs(md.c_str(), stdout);
  } else {
    std::ofstream out(table_path);
    out << md;
    if (!out) {
      std::fprintf(stderr, "lidarq-bench-plot: %s: cannot write\n", table_path.c_str());
      return 1;
    }
  }
  if (!images.empty()) {
    const std::set<std::string> wanted(which.begin(), which.end());
    if (auto s = plots(runs.front().run, images, cpu_time ? YAxis::cpu : YAxis::wall, wanted); !s) {
      std::fprintf(stderr, "lidarq-bench-plot: %s\n", s.error().message.c_str());
      return 1;
    }
  }
  return 0;
}
