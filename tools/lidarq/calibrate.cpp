// `lidarq calibrate`: the reference intensity γ_ref from frames the user knows are nominal,
// by robust statistics of their mean intensities, written as a config file that score and
// scan read with --config.

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "source_frames.hpp"
#include "frame_loader.hpp"

namespace lidarq::cli {

namespace {

struct CalibrateOptions {
  FrameInputOptions inputs;
  SourceCli sources;
  std::string out;
  bool json = false;
  std::vector<std::string> files;
};

// Median, MAD and percentiles of a sample (linear interpolation between order statistics).
struct Summary {
  std::size_t n = 0;
  double median = NAN, mad = NAN, p5 = NAN, p25 = NAN, p75 = NAN, p95 = NAN, min = NAN, max = NAN;
};

double percentile(const std::vector<double>& sorted, double p) {
  const double pos = p / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, sorted.size() - 1);
  return sorted[i] + (pos - static_cast<double>(i)) * (sorted[j] - sorted[i]);
}

Summary summarize(std::vector<double> v) {
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = percentile(v, 50);
  s.p5 = percentile(v, 5);
  s.p25 = percentile(v, 25);
  s.p75 = percentile(v, 75);
  s.p95 = percentile(v, 95);
  s.min = v.front();
  s.max = v.back();
  std::vector<double> dev;
  for (double x : v) dev.push_back(std::abs(x - s.median));
  std::sort(dev.begin(), dev.end());
  s.mad = percentile(dev, 50);
  return s;
}

Json summary_json(const Summary& s) {
  return Json{{"n", s.n}, {"median", s.median}, {"mad", s.mad}, {"p5", s.p5}, {"p25", s.p25},
              {"p75", s.p75}, {"p95", s.p95}, {"min", s.min}, {"max", s.max}};
}

std::string summary_text(const Summary& s) {
  return fmt::format("median {:.4g}  MAD {:.4g}  p5 {:.4g}  p25 {:.4g}  p75 {:.4g}  p95 {:.4g}  (n={}, {:.4g}..{:.4g})",
                     s.median, s.mad, s.p5, s.p25, s.p75, s.p95, s.n, s.min, s.max);
}

bool is_number(const std::string& s) {
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

// key -> value text: the setup options the user gave (command line or --config), the sensor in
// force when it is a preset (the default's too, so the file does not depend on which preset is
// the default), and the cell in force: γ_ref is a cell mean, valid for this cell size only.
Result<std::vector<std::pair<std::string, std::string>>> carried(const FrameInputOptions& inputs,
                                                                 const FrameSetup& setup,
                                                                 double gamma_ref) {
  auto request = setup_request(inputs.setup);
  if (!request) return request.error();
  auto requested = requested_options(*request);
  if (!requested) return requested.error();
  SetupOptions o = std::move(requested).value();
  if (!o.sensor && setup.sensor != kCustomSensor) o.sensor = setup.sensor;
  o.labels.reset();  // labels change the records, not the score
  o.cell = setup.cell();
  o.gamma_ref = gamma_ref;
  return option_texts(o);
}

Status write_config(const std::string& path, const std::vector<std::pair<std::string, std::string>>& keys,
                    const std::string& comment) {
  const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  const bool toml = path.size() >= 5 && path.compare(path.size() - 5, 5, ".toml") == 0;
  if (!json && !toml) return fail(Errc::invalid_argument, path + ": --out must end .toml or .json");
  std::string text;
  if (json) {
    Json j = Json::object();
    for (const auto& [k, v] : keys) j[k] = is_number(v) ? Json::parse(v) : Json(v);
    text = j.dump(2) + "\n";
  } else {
    text = comment;
    for (const auto& [k, v] : keys)
      text += k + " = " + (is_number(v) ? v : Json(v).dump()) + "\n";  // JSON quoting is valid TOML
  }
  // Write beside and rename, so a failed write never leaves half a config.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
    f << text;
    f.close();
    if (!f) return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  }
  return {};
}

int run_calibrate(CalibrateOptions& o) {
  auto setup = resolve_frame_inputs(o.inputs, o.files, GridCheck::per_frame);
  if (!setup) return usage_error(setup.error().message);
  // The reference scorer's per-cell mean intensities are exactly what K compares with γ_ref.
  auto scorer = make_reference_scorer();
  std::vector<double> frame_means, cell_means;
  Json frames = Json::array();
  int errors = 0;
  auto sources = source_options(o.sources, o.inputs.setup);
  if (!sources) return usage_error(sources.error().message);
  for (const auto& path : o.files) {
    for_each_frame(path, *setup, *sources, 0, [&](InputFrame& input) {
    Result<SetupFrame>& frame = input.image;
    Result<FrameScore> scored = frame ? scorer->score(frame->image, setup->metric) : frame.error();
    if (!scored) {
      ++errors;
      std::cerr << "lidarq: " << scored.error().with_context(path).message << '\n';
      return true;
    }
    double sum = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < frame->image.range.size(); ++i)
      if (frame->image.range[i] > 0) {
        sum += frame->image.intensity[i];
        ++n;
      }
    if (n == 0) {
      std::cerr << "lidarq: " << quote_bytes(path) << ": no returns; not used for calibration\n";
      return true;
    }
    frame_means.push_back(sum / static_cast<double>(n));
    std::vector<double> cells;
    for (double m : scored->mean_intensity)
      if (std::isfinite(m)) cells.push_back(m);
    cell_means.insert(cell_means.end(), cells.begin(), cells.end());
    const Summary cs = summarize(cells);
    Json entry = {{"source", path}, {"mean_intensity", frame_means.back()}, {"pixels", n},
                  {"cells_occupied", cells.size()}, {"cell_mean_median", cs.median}};
    if (input.container) entry["frame_index"] = input.frame_index;
    frames.push_back(std::move(entry));
    return true;
    });
  }
  if (frame_means.empty()) return failed("no frame could be used for calibration");
  const Summary fs = summarize(frame_means), cs = summarize(cell_means);
  // γ_ref is compared with each cell's mean (K is per cell), so it is the median cell mean.
  const double gamma_ref = cs.median;
  const std::string comment = fmt::format(
      "# lidarq calibrate: reference intensity from {} nominal frames\n"
      "# frame mean intensity: {}\n# cell mean intensity:  {}\n"
      "# gamma-ref = median of the cell mean intensities (K compares each cell's mean with it)\n",
      fs.n, summary_text(fs), summary_text(cs));
  if (o.json) {
    std::cout << Json{{"frames", frames}, {"frame_mean_intensity", summary_json(fs)},
                      {"cell_mean_intensity", summary_json(cs)}, {"gamma_ref", gamma_ref}}
                     .dump(2)
              << '\n';
  } else {
    for (const auto& f : frames)
      fmt::print("{}: mean intensity {:.4g} over {} pixels, median cell mean {:.4g} over {} cells\n",
                 f["source"].get<std::string>(), f["mean_intensity"].get<double>(),
                 f["pixels"].get<std::size_t>(), f["cell_mean_median"].get<double>(),
                 f["cells_occupied"].get<std::size_t>());
    fmt::print("frame mean intensity: {}\ncell mean intensity:  {}\nsuggested gamma-ref = {:.6g} "
               "(median cell mean intensity)\n",
               summary_text(fs), summary_text(cs), gamma_ref);
  }
  if (!o.out.empty()) {
    auto keys = carried(o.inputs, *setup, gamma_ref);
    if (!keys) return failed(keys.error().message);
    if (auto ok = write_config(o.out, *keys, comment); !ok) return failed(ok.error().message);
    if (!o.json) fmt::print("wrote {}\n", o.out);
  }
  return errors ? kExitFailed : kExitOk;
}

}  // namespace

Command add_calibrate_command(CLI::App& parent) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* app = parent.add_subcommand(
      "calibrate", "Reference intensity (gamma-ref) from nominal frames, as a config file");
  add_frame_input_options(*app, o->inputs);
  add_source_options(*app, o->sources);
  app->add_option("--out", o->out,
                  "Write a config (.toml or .json) for score/scan/lidarq-monitor-replay "
                  "--config: gamma-ref, the sensor and cell in force, and the frame options "
                  "given here")
      ->group("Output");
  app->add_flag("--json", o->json, "Print the statistics as JSON")->group("Output");
  app->add_option("FILE", o->files, "Nominal frames (clear weather, working sensor); a capture gives all its frames")->required();
  app->footer("Statistics: per frame the mean intensity of pixels with a return and each "
              "cell's mean; across frames median, MAD, p5/p25/p75/p95 of both. gamma-ref is "
              "the median cell mean. Exit status: 0 ok, 1 a file failed (the others are still "
              "used), 2 bad options.");
  return {app, [o] { return run_calibrate(*o); }};
}

}  // namespace lidarq::cli
