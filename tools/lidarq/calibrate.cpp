// `lidarq calibrate`: what "normal" is for one sensor, from frames the user knows are nominal:
// the reference intensity γ_ref (robust statistics of their mean intensities), then their
// scores under it (the nominal distribution) and thresholds at chosen false-alarm rates
// (lidarq/calibration.hpp), written as a config file that score, scan and the replay read
// with --config.

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "lidarq/calibration.hpp"
#include "source_frames.hpp"
#include "frame_loader.hpp"

namespace lidarq::cli {

namespace {

struct CalibrateOptions {
  FrameInputOptions inputs;
  SourceCli sources;
  std::string out;
  std::string fpr = "0.01,0.05";
  bool json = false;
  std::vector<std::string> files;
};

// Median, MAD and percentiles of a sample (linear interpolation between order statistics).
struct Summary {
  std::size_t n = 0;
  double median = NAN, mad = NAN, p5 = NAN, p25 = NAN, p75 = NAN, p95 = NAN, min = NAN, max = NAN;
};

double percentile(const std::vector<double>& sorted, double p) { return percentile_of_sorted(sorted, p); }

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

// --fpr: "none", or rates separated by commas.
Result<std::vector<double>> parse_fprs(const std::string& text) {
  std::vector<double> out;
  if (text == "none") return out;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, comma - at);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !(v > 0 && v < 1))
      return fail(Errc::invalid_argument,
                  fmt::format("--fpr {}: '{}' is not a false-alarm rate between 0 and 1 (or "
                              "'none')", text, item));
    out.push_back(v);
    at = comma + 1;
  }
  return out;
}

Json calibration_json(const Calibration& c) {
  Json t = Json::array();
  for (std::size_t i = 0; i < c.fpr.size(); ++i) t.push_back({{"fpr", c.fpr[i]}, {"threshold", c.thresholds[i]}});
  return Json{{"model", c.model}, {"serial", c.serial.empty() ? Json(nullptr) : Json(c.serial)},
              {"frames", c.frames}, {"median", c.median}, {"mad", c.mad},
              {"p1", c.quantiles[1]}, {"p5", c.quantiles[5]}, {"p25", c.quantiles[25]},
              {"p75", c.quantiles[75]}, {"p95", c.quantiles[95]}, {"thresholds", t}};
}

std::string calibration_text(const Calibration& c) {
  std::string out = fmt::format(
      "nominal score (gamma-ref on): median {:.4g}  MAD {:.4g}  p1 {:.4g}  p5 {:.4g}  p95 {:.4g}  "
      "(n={}, {:.4g}..{:.4g})\n",
      c.median, c.mad, c.quantiles[1], c.quantiles[5], c.quantiles[95], c.frames,
      c.quantiles.front(), c.quantiles.back());
  for (std::size_t i = 0; i < c.fpr.size(); ++i)
    out += fmt::format("threshold at false-alarm rate {}: {:.6g} (level {} below it)\n", c.fpr[i],
                       c.thresholds[i], i == 0 ? "2 ERROR" : "1 WARN");
  return out;
}

// The unit the frames come from. Only the setup's sensor is known for files; a capture's
// source names its model and serial (its record_fields), which take over here once frames
// come through a FrameSource.
// The sensor the calibration is for: the model and serial a capture's frames name ("sensor" in
// their record_fields), else the setup's preset.
struct SeenSensor {
  std::string model, serial;       // the first unit's
  std::vector<std::string> units;  // every distinct unit, "MODEL (serial S)"
  // The intensity field each capture's frames name (Ouster: signal or reflectivity), by source:
  // γ_ref is a mean of one field, so the config says which.
  std::map<std::string, std::string> field_of;
};
void set_identity(Calibration& c, const FrameSetup& setup, const SeenSensor& seen) {
  c.model = seen.model.empty() ? setup.sensor : seen.model;
  c.serial = seen.serial;
}
void note_sensor(const std::string& source, const std::string& record_fields, SeenSensor& seen) {
  const Json fields = Json::parse(record_fields, nullptr, false);
  if (fields.is_object() && fields.value("intensity_field", Json()).is_string())
    seen.field_of.emplace(source, fields["intensity_field"].get<std::string>());
  if (!fields.is_object() || !fields.contains("sensor") || !fields["sensor"].is_object()) return;
  const Json& s = fields["sensor"];
  if (seen.model.empty() && s.value("model", Json()).is_string()) seen.model = s["model"];
  if (seen.serial.empty() && s.value("serial", Json()).is_string()) seen.serial = s["serial"];
  const std::string model = s.value("model", Json()).is_string() ? s["model"].get<std::string>() : "";
  const std::string serial = s.value("serial", Json()).is_string() ? s["serial"].get<std::string>() : "";
  if (model.empty() && serial.empty()) return;
  const std::string unit = serial.empty() ? model : fmt::format("{} (serial {})", model, serial);
  if (std::find(seen.units.begin(), seen.units.end(), unit) == seen.units.end())
    seen.units.push_back(unit);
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
                                                                 double gamma_ref,
                                                                 const std::string& field) {
  auto request = setup_request(inputs.setup);
  if (!request) return request.error();
  auto requested = requested_options(*request);
  if (!requested) return requested.error();
  SetupOptions o = std::move(requested).value();
  if (!o.sensor && setup.sensor != kCustomSensor) o.sensor = setup.sensor;
  o.labels.reset();  // labels change the records, not the score
  o.cell = setup.cell();
  o.gamma_ref = gamma_ref;
  if (!o.intensity_field && !field.empty()) o.intensity_field = field;
  return option_texts(o);
}

using Entries = std::vector<std::pair<std::string, std::vector<std::string>>>;

// A value as TOML/JSON text: numbers as they are, anything else quoted (JSON quoting is valid
// TOML). Text strtod reads but JSON does not ("0123", "nan", "1.") stays text, as do the sensor's
// model and serial, which are names whatever their digits.
Json value_json(const std::string& v, bool text = false) {
  if (text || !is_number(v)) return Json(v);
  Json j = Json::parse(v, nullptr, false);
  return j.is_discarded() || !j.is_number() ? Json(v) : j;
}
bool is_name_key(const std::string& key) {
  return key == "calibration-model" || key == "calibration-serial";
}

Status write_config(const std::string& path, const Entries& keys, const std::string& comment) {
  const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  const bool toml = path.size() >= 5 && path.compare(path.size() - 5, 5, ".toml") == 0;
  if (!json && !toml) return fail(Errc::invalid_argument, path + ": --out must end .toml or .json");
  std::string text;
  if (json) {
    Json j = Json::object();
    for (const auto& [k, v] : keys) {
      if (v.size() == 1) {  // a list of one reads back the same
        j[k] = value_json(v[0], is_name_key(k));
      } else {
        Json a = Json::array();
        for (const auto& x : v) a.push_back(value_json(x));
        j[k] = std::move(a);
      }
    }
    text = j.dump(2) + "\n";
  } else {
    text = comment;
    for (const auto& [k, v] : keys) {
      if (v.size() == 1) {  // a list of one reads back the same
        text += k + " = " + value_json(v[0], is_name_key(k)).dump() + "\n";
      } else {
        std::string list;
        for (const auto& x : v) list += (list.empty() ? "" : ", ") + value_json(x).dump();
        text += k + " = [" + list + "]\n";
      }
    }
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
  auto fprs = parse_fprs(o.fpr);
  if (!fprs) return usage_error(fprs.error().message);
  // The reference scorer's per-cell mean intensities are exactly what K compares with γ_ref.
  auto scorer = make_reference_scorer();
  std::vector<double> frame_means, cell_means;
  std::vector<FrameScore> scored_frames;  // rescored under the γ_ref found, for the distribution
  Json frames = Json::array();
  int errors = 0;
  SeenSensor seen;
  auto sources = source_options(o.sources, o.inputs);
  if (!sources) return usage_error(sources.error().message);
  for (const auto& path : o.files) {
    for_each_frame(path, *setup, *sources, 0, [&](InputFrame& input) {
    Result<SetupFrame>& frame = input.image;
    if (input.container) note_sensor(path, input.record_fields, seen);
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
    scored_frames.push_back(std::move(scored).value());
    const Summary cs = summarize(cells);
    Json entry = {{"source", path}, {"mean_intensity", frame_means.back()}, {"pixels", n},
                  {"cells_occupied", cells.size()}, {"cell_mean_median", cs.median}};
    if (input.container) entry["frame_index"] = input.frame_index;
    frames.push_back(std::move(entry));
    return true;
    });
  }
  if (frame_means.empty()) return failed("no frame could be used for calibration");
  // The field the captures read as intensity: one, or the frames are of several scales.
  std::string field;
  for (const auto& [source, f] : seen.field_of) {
    if (field.empty()) field = f;
    if (f != field)
      return failed(fmt::format(
          "calibrate: the captures' intensity is of two fields ({} in {}, {} in {}), each with its "
          "own gamma-ref: calibrate them apart, or give --intensity-field",
          seen.field_of.begin()->second, quote_bytes(seen.field_of.begin()->first), f,
          quote_bytes(source)));
  }
  const Summary fs = summarize(frame_means), cs = summarize(cell_means);
  // γ_ref is compared with each cell's mean (K is per cell), so it is the median cell mean.
  const double gamma_ref = cs.median;
  // The nominal scores under the config this run writes: the setup with this γ_ref.
  MetricConfig calibrated = setup->metric;
  calibrated.gamma_ref = gamma_ref;
  std::vector<double> scores;
  for (std::size_t i = 0; i < scored_frames.size(); ++i) {
    const std::optional<double> score = rescore(scored_frames[i], calibrated);
    frames[i]["score"] = score ? number_or_null(*score) : Json(nullptr);
    if (score) scores.push_back(*score);
  }
  auto calibration = calibrate_scores(scores, *fprs);
  if (calibration) set_identity(*calibration, *setup, seen);
  const std::string comment = fmt::format(
      "# lidarq calibrate: reference intensity from {} nominal frames\n"
      "# frame mean intensity: {}\n# cell mean intensity:  {}\n"
      "# gamma-ref = median of the cell mean intensities (K compares each cell's mean with it)\n",
      fs.n, summary_text(fs), summary_text(cs));
  if (o.json) {
    Json j{{"frames", frames}, {"frame_mean_intensity", summary_json(fs)},
           {"cell_mean_intensity", summary_json(cs)}, {"gamma_ref", gamma_ref}};
    j["calibration"] = calibration ? calibration_json(*calibration) : Json(nullptr);
    std::cout << j.dump(2) << '\n';
  } else {
    for (const auto& f : frames)
      fmt::print("{}: mean intensity {:.4g} over {} pixels, median cell mean {:.4g} over {} cells, "
                 "score {}\n",
                 f["source"].get<std::string>(), f["mean_intensity"].get<double>(),
                 f["pixels"].get<std::size_t>(), f["cell_mean_median"].get<double>(),
                 f["cells_occupied"].get<std::size_t>(), f["score"].dump());
    fmt::print("frame mean intensity: {}\ncell mean intensity:  {}\nsuggested gamma-ref = {:.6g} "
               "(median cell mean intensity)\n",
               summary_text(fs), summary_text(cs), gamma_ref);
    if (calibration) std::cout << calibration_text(*calibration);
  }
  // Frames of several units: what is normal differs by unit (docs/EVALUATION.md section 8), so
  // one calibration of them all would fit none; the statistics are shown, nothing is written.
  if (seen.units.size() > 1)
    return failed(fmt::format("calibrate: the frames come from {} units ({}); a calibration is "
                              "for one unit, whose nominal scores differ from another's: "
                              "calibrate each unit on its own frames",
                              seen.units.size(), fmt::join(seen.units, ", ")));
  // Too few frames for a rate: the statistics above are still shown, but no config is written,
  // since its thresholds would claim a false-alarm rate the frames cannot support.
  if (!calibration)
    return failed("calibrate: " + calibration.error().message +
                  "; give more nominal frames, a larger --fpr, or --fpr none for gamma-ref alone");
  if (!o.out.empty()) {
    auto keys = carried(o.inputs, *setup, gamma_ref, field);
    if (!keys) return failed(keys.error().message);
    Entries entries;
    for (auto& [k, v] : *keys) entries.push_back({k, {v}});
    for (auto& e : calibration_entries(*calibration)) entries.push_back(std::move(e));
    const std::string note = fmt::format(
        "# {}# calibration-* keys: the nominal score distribution (quantiles: p0..p100)\n"
        "# and thresholds at false-alarm rates calibration-fpr; score/scan/replay judge frames by them\n",
        calibration_text(*calibration).substr(0, calibration_text(*calibration).find('\n') + 1));
    if (auto ok = write_config(o.out, entries, comment + note); !ok) return failed(ok.error().message);
    if (!o.json) fmt::print("wrote {}\n", o.out);
  }
  return errors ? kExitFailed : kExitOk;
}

}  // namespace

Command add_calibrate_command(CLI::App& parent) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* app = parent.add_subcommand(
      "calibrate",
      "What is normal for a sensor, from nominal frames: gamma-ref, the nominal score "
      "distribution and thresholds at --fpr, as a config file");
  add_frame_input_options(*app, o->inputs);
  add_source_options(*app, o->sources);
  app->add_option("--out", o->out,
                  "Write a config (.toml or .json) for score/scan/lidarq-monitor-replay "
                  "--config: gamma-ref, the sensor and cell in force, and the frame options "
                  "given here")
      ->group("Output");
  app->add_option("--fpr", o->fpr,
                  "False-alarm rates to set thresholds at, comma-separated (the share of nominal "
                  "frames flagged; each needs 1/rate frames), or 'none' for gamma-ref alone")
      ->capture_default_str()
      ->group("Output");
  app->add_flag("--json", o->json, "Print the statistics as JSON")->group("Output");
  app->add_option("FILE", o->files, "Nominal frames (clear weather, working sensor); a capture gives all its frames")->required();
  app->footer("Statistics: per frame the mean intensity of pixels with a return and each "
              "cell's mean; across frames median, MAD, p5/p25/p75/p95 of both. gamma-ref is "
              "the median cell mean. Then each frame's score under that gamma-ref: their "
              "median, MAD and percentiles, and per --fpr rate the threshold that many "
              "nominal frames score below (with n frames and k = floor(rate*n), midway "
              "between the k-th and the k+1-th lowest score). The config (--out) holds the setup, gamma-ref and these (calibration-* "
              "keys: model, serial where the data names one, frames, median, mad, quantiles "
              "p0..p100, fpr, thresholds); score, "
              "scan and lidarq-monitor-replay --config then judge each frame: level 2 ERROR "
              "below the smallest rate's threshold, 1 WARN below the largest's. Exit status: "
              "0 ok, 1 a file failed (the others are still used), too few frames for a "
              "rate, or frames of several units (captures naming different models or serials; "
              "nothing written), 2 bad options.");
  return {app, [o] { return run_calibrate(*o); }};
}

}  // namespace lidarq::cli
