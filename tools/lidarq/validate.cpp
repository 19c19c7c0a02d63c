// `lidarq validate`: the same frames through the Vulkan scorer and a host scorer (the
// double-precision reference by default), cell by cell, with a verdict against tolerances:
// what a user runs on a new GPU or driver before trusting its scores.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <string_view>

#include "commands.hpp"
#include "frame_loader.hpp"

namespace lidarq::cli {

namespace {

struct ValidateOptions {
  FrameInputOptions inputs;
  std::string device;
  std::string against = "reference";
  double tolerance_moran = 1e-4;
  double tolerance_score = 1e-5;
  bool json = false;
  std::vector<std::string> files;
};

// How far one frame's device scores are from the host's.
struct Comparison {
  double max_moran = 0;     // max |ΔI| over cells occupied in both
  double max_weighted = 0;  // max |Δ(K·I)|
  double score = 0;         // |Δscore|; infinite when only one side has a score
  int mismatches = 0;       // cells over tolerance, or occupied/valid on one side only
  int status_mismatches = 0;  // of those, cells whose state differs (empty, non-finite, finite)
  std::string first_status_mismatch;  // "cell 12: empty on the device, finite on the host"
  bool status_differs = false;
  bool pass = false;
};

// A cell's state before its numbers: both sides must agree on it exactly, whatever the
// tolerances (a cell empty on one side only, or NaN against a number, is never "close").
const char* cell_state(const FrameScore& f, std::size_t i, const MetricConfig& config) {
  if (f.n[i] <= 0) return "empty";
  if (!std::isfinite(combine(f.moran[i], f.multiplier[i], config.intensity))) return "non-finite";
  if (std::isnan(f.mean_intensity[i])) return "finite, mean intensity NaN";
  return "finite";
}

double diff(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return 0;
  if (std::isnan(a) || std::isnan(b)) return INFINITY;
  return std::abs(a - b);
}

Comparison compare(const FrameScore& dev, const FrameScore& host, const MetricConfig& config,
                   const ValidateOptions& o) {
  Comparison c;
  c.status_differs = dev.status != host.status;
  const std::size_t cells = std::min(dev.moran.size(), host.moran.size());
  c.mismatches += static_cast<int>(std::max(dev.moran.size(), host.moran.size()) - cells);
  for (std::size_t i = 0; i < cells; ++i) {
    const std::string_view sd = cell_state(dev, i, config), sh = cell_state(host, i, config);
    if (sd != sh || dev.n[i] != host.n[i]) {
      ++c.mismatches;
      if (sd != sh && c.status_mismatches++ == 0)
        c.first_status_mismatch =
            fmt::format("cell {}: {} on the device, {} on the host", i, sd, sh);
      continue;
    }
    if (sd != "finite" && sd != "finite, mean intensity NaN") continue;
    const double dm = diff(dev.moran[i], host.moran[i]);
    const double dw = diff(combine(dev.moran[i], dev.multiplier[i], config.intensity),
                           combine(host.moran[i], host.multiplier[i], config.intensity));
    c.max_moran = std::max(c.max_moran, dm);
    c.max_weighted = std::max(c.max_weighted, dw);
    if (!(dm <= o.tolerance_moran) || !(dw <= o.tolerance_moran)) ++c.mismatches;
  }
  c.score = diff(dev.score.value_or(NAN), host.score.value_or(NAN));
  c.pass = !c.status_differs && c.mismatches == 0 && c.status_mismatches == 0 &&
           c.score <= o.tolerance_score;
  return c;
}

Json comparison_json(const std::string& path, const Comparison& c, const FrameScore& dev,
                     const FrameScore& host) {
  return Json{{"source", path},
              {"verdict", c.pass ? "PASS" : "FAIL"},
              {"max_abs_moran", number_or_null(c.max_moran)},
              {"max_abs_weighted", number_or_null(c.max_weighted)},
              {"abs_score", number_or_null(c.score)},
              {"mismatches", c.mismatches},
              {"status_mismatches", c.status_mismatches},
              {"first_status_mismatch", c.first_status_mismatch.empty()
                                            ? Json(nullptr)
                                            : Json(c.first_status_mismatch)},
              {"cells", dev.grid.cells()},
              {"score_device", number_or_null(dev.score.value_or(NAN))},
              {"score_host", number_or_null(host.score.value_or(NAN))},
              {"status_device", to_string(dev.status)},
              {"status_host", to_string(host.status)}};
}

int run_validate(ValidateOptions& o) {
  auto setup = resolve_frame_inputs(o.inputs, o.files, GridCheck::per_frame);
  if (!setup) return usage_error(setup.error().message);
  const Json setup_record = setup_json(*setup);  // what made the frames, for error entries
  if (o.tolerance_moran < 0 || o.tolerance_score < 0)
    return usage_error("--tolerance-moran and --tolerance-score must be >= 0");
  // No fallback: a device that fails must show, not be replaced by the host it is checked
  // against.
  const BackendOptions device{Backend::vulkan, o.device, std::nullopt};
  auto against = parse_backend(o.against);
  if (!against) return usage_error(against.error().message);
  const BackendOptions host{*against, "", std::nullopt};
  return run_with_scorer(device, [&](Scorer& gpu) {
    return run_with_scorer(host, [&](Scorer& cpu) {
      int failures = 0, errors = 0;
      Json frames = Json::array();
      if (!o.json)
        fmt::print("device: {} ({})  against: {}\ntolerances: |dI|, |d(K*I)| <= {:g}, |dscore| <= {:g}\n",
                   gpu.device(), to_string(gpu.backend()), to_string(cpu.backend()), o.tolerance_moran, o.tolerance_score);
      for (const auto& path : o.files) {
        auto frame = load_frame(path, *setup);
        Result<FrameScore> dev = frame ? gpu.score(frame->image, setup->metric) : frame.error();
        Result<FrameScore> ref = dev ? cpu.score(frame->image, setup->metric) : dev.error();
        if (!ref) {
          ++errors;
          std::cerr << "lidarq: " << ref.error().with_context(path).message << '\n';
          if (o.json) frames.push_back(error_record(path, ref.error(), &setup_record));
          continue;
        }
        const Comparison c = compare(*dev, *ref, setup->metric, o);
        failures += !c.pass;
        if (o.json) {
          frames.push_back(comparison_json(path, c, *dev, *ref));
        } else {
          fmt::print("{}  {}: max|dI| {:.3g}  max|d(K*I)| {:.3g}  |dscore| {:.3g}  mismatches {}/{}{}{}\n",
                     c.pass ? "PASS" : "FAIL", path, c.max_moran, c.max_weighted, c.score,
                     c.mismatches, dev->grid.cells(),
                     c.status_differs ? fmt::format("  status {} vs {}", to_string(dev->status),
                                                    to_string(ref->status))
                                      : "",
                     c.status_mismatches
                         ? fmt::format("  {} cells differ in state ({})", c.status_mismatches,
                                       c.first_status_mismatch)
                         : "");
        }
      }
      const bool pass = failures == 0 && errors == 0;
      const std::string verdict = fmt::format(
          "{}: {} of {} frames within tolerance{}", pass ? "PASS" : "FAIL",
          o.files.size() - static_cast<std::size_t>(failures + errors), o.files.size(),
          errors ? fmt::format(", {} could not be scored", errors) : "");
      if (o.json)
        std::cout << Json{{"device", gpu.device()}, {"against", to_string(cpu.backend())},
                          {"tolerance_moran", o.tolerance_moran},
                          {"tolerance_score", o.tolerance_score}, {"frames", frames},
                          {"verdict", pass ? "PASS" : "FAIL"}}
                         .dump(2)
                  << '\n';
      else
        fmt::print("{}\n", verdict);
      return static_cast<int>(pass ? kExitOk : kExitFailed);
    });
  });
}

}  // namespace

Command add_validate_command(CLI::App& parent) {
  auto o = std::make_shared<ValidateOptions>();
  CLI::App* app = parent.add_subcommand(
      "validate", "Check the Vulkan scores against the reference on your frames and device");
  add_frame_input_options(*app, o->inputs);
  app->add_option("--device", o->device, "Vulkan device: index or name substring")->group("Backend");
  app->add_option("--against", o->against, "Host scorer to compare with: reference or cpu")
      ->check(CLI::IsMember({"reference", "cpu"}))
      ->group("Backend");
  app->add_option("--tolerance-moran", o->tolerance_moran,
                  "Largest allowed |dI| and |d(K*I)| per cell (default 1e-4)");
  app->add_option("--tolerance-score", o->tolerance_score,
                  "Largest allowed |dscore| per frame (default 1e-5)");
  app->add_flag("--json", o->json, "Print one JSON document instead of text");
  app->add_option("FILE", o->files, "Frames to check")->required();
  app->footer("A frame passes when its status and every cell's n and state (empty, non-finite, "
              "finite) match and |dI|, |d(K*I)| and |dscore| are within the tolerances.\nExit status: 0 every frame passes, 1 a frame fails or "
              "cannot be scored, 2 bad options, 3 Vulkan validation messages.");
  return {app, [o] { return run_validate(*o); }};
}

}  // namespace lidarq::cli
