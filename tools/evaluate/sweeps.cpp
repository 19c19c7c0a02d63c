// Collecting the frames (synthetic scenes per sensor and seed, real clean frames, each clean and
// with every noise model at every severity) and the severity-sweep section of the report.

#include <cmath>
#include <iostream>
#include <map>

#include <fmt/format.h>

#include "study.hpp"

namespace lidarq::eval {

namespace {

// One clean cloud and its noisy versions, scored.
Status sweep_cloud(Study& study, const SensorSetup& sensor, const PointCloud& clean,
                   const std::string& source, bool real, double gamma_ref, uint64_t seed) {
  auto add = [&](Result<Eval> e, const std::string& kind, double severity) -> Status {
    if (!e) return e.error().with_context(source);
    e->source = source;
    e->kind = kind;
    e->severity = severity;
    e->real = real;
    study.evals.push_back(std::move(e).value());
    return {};
  };
  LIDARQ_TRY(add(evaluate(study, sensor, clean, gamma_ref), "clean", 0.0));
  for (NoiseKind kind : noise_kinds()) {
    for (double s : study.severities()) {
      // One noise stream per frame and kind, the same at every severity (common random
      // numbers): a sweep then varies only the severity, not where the dust sector or the
      // spray clouds happen to fall.
      const uint64_t noise_seed = seed * 7919 + static_cast<uint64_t>(kind) * 101;
      auto noisy = add_noise(clean, sensor.preset, NoiseSpec{kind, s}, noise_seed);
      if (!noisy) return noisy.error().with_context(source);
      LIDARQ_TRY(add(evaluate(study, sensor, *noisy, gamma_ref), to_string(kind), s));
    }
  }
  return {};
}

}  // namespace

Status collect(Study& study) {
  for (SensorSetup& sensor : study.sensors) {
    std::vector<PointCloud> clean;
    for (uint64_t seed : study.seeds()) {
      auto c = synthetic_frame(sensor.preset, make_scene(scene_params(seed), seed), seed);
      if (!c) return c.error();
      clean.push_back(std::move(c).value());
    }
    std::vector<const PointCloud*> refs;
    for (const auto& c : clean) refs.push_back(&c);
    sensor.gamma_ref = median_intensity(refs);
    for (std::size_t i = 0; i < clean.size(); ++i) {
      const uint64_t seed = study.seeds()[i];
      LIDARQ_TRY(sweep_cloud(study, sensor, clean[i], fmt::format("synthetic seed {}", seed),
                             false, sensor.gamma_ref, seed));
      std::cerr << fmt::format("  {} synthetic seed {}: {} frames so far\n", sensor.preset.name,
                               seed, study.evals.size());
    }
    if (sensor.real_folder.empty()) continue;
    std::vector<PointCloud> real;
    std::vector<std::string> names;
    for (const auto& path : files_in(study.data / sensor.real_folder, sensor.real_suffix)) {
      auto c = read_real(path);
      if (!c) return c.error();
      real.push_back(std::move(c).value());
      names.push_back(sensor.real_folder + "/" + path.filename().string());
      if (study.quick && real.size() >= 2) break;
    }
    refs.clear();
    for (const auto& c : real) refs.push_back(&c);
    if (real.empty()) continue;
    sensor.real_gamma_ref = median_intensity(refs);
    for (std::size_t i = 0; i < real.size(); ++i) {
      LIDARQ_TRY(sweep_cloud(study, sensor, real[i], names[i], true, sensor.real_gamma_ref, 1000 + i));
      std::cerr << fmt::format("  {}: {} frames so far\n", names[i], study.evals.size());
    }
  }
  return {};
}

std::string severity_sweeps(Study& study) {
  std::string md;
  std::vector<std::string> violations;
  int sequences = 0, monotone_means = 0;
  for (const SensorSetup& sensor : study.sensors) {
    const Variant v = study.chosen_for(sensor.preset.name);
    Variant paper = v;
    paper.intensity = true;
    paper.mode = IntensityMode::paper;
    for (bool real : {false, true}) {
      // mean score per kind and severity (severity 0 = the clean frames)
      std::map<std::string, std::map<double, std::vector<double>>> by;
      std::map<std::string, std::map<double, std::vector<double>>> by_paper;
      std::vector<double> clean, clean_paper;
      for (const Eval& e : study.evals) {
        if (e.sensor != sensor.preset.name || e.real != real || e.kind.starts_with("fp:")) continue;
        if (e.kind == "clean") {
          clean.push_back(e.score(v));
          clean_paper.push_back(e.score(paper));
        } else {
          by[e.kind][e.severity].push_back(e.score(v));
          by_paper[e.kind][e.severity].push_back(e.score(paper));
        }
      }
      if (clean.empty()) continue;
      const std::string what = real ? sensor.real_folder + " (real, noise added)"
                                    : "synthetic scenes";
      md += fmt::format("\n### {} — {}, {} clean frames\n\n", sensor.preset.name, what, clean.size());
      md += "Mean score, chosen defaults (" + v.name() + "; in brackets the paper's K·I, k = " +
            fmt::format("{:g}", v.k) + "):\n\n| model | clean |";
      for (double s : study.severities()) md += fmt::format(" s={:g} |", s);
      md += "\n|---|---|";
      for (std::size_t i = 0; i < study.severities().size(); ++i) md += "---|";
      md += "\n";
      plot::LinePlot p;
      p.title = fmt::format("{}: score vs severity ({})", sensor.preset.name, what);
      p.x_label = "severity";
      p.y_label = "frame score (" + v.name() + ")";
      std::size_t color = 0;
      for (const auto& [kind, per] : by) {
        md += fmt::format("| {} | {:.3f} ({:.3f}) |", kind, mean(clean), mean(clean_paper));
        plot::Series series{kind, {0.0}, {mean(clean)}, palette(color++), false};
        std::vector<double> seq = {mean(clean)};
        for (const auto& [s, scores] : per) {
          md += fmt::format(" {:.3f} ({:.3f}) |", mean(scores), mean(by_paper[kind][s]));
          series.x.push_back(s);
          series.y.push_back(mean(scores));
          seq.push_back(mean(scores));
        }
        md += "\n";
        p.series.push_back(std::move(series));
        ++sequences;
        bool mono = true;
        for (std::size_t i = 1; i < seq.size(); ++i) {
          if (seq[i] > seq[i - 1]) {
            mono = false;
            violations.push_back(fmt::format(
                "{} / {} / {}: mean score rises from {:.3f} at s={:g} to {:.3f} at s={:g}",
                sensor.preset.name, what, kind, seq[i - 1],
                i == 1 ? 0.0 : study.severities()[i - 2], seq[i], study.severities()[i - 1]));
          }
        }
        monotone_means += mono;
      }
      md += "\n" + save_plot(study, fmt::format("eval_severity_{}{}.png", sensor.preset.name,
                                                real ? "_real" : ""), p);
    }
  }
  std::string head = fmt::format(
      "Each noise model at each severity on every clean frame; the table gives the mean over "
      "frames. **{} of {} mean curves fall monotonically** from the clean score through every "
      "severity step.\n",
      monotone_means, sequences);
  if (!violations.empty()) {
    head += "\nWhere they do not:\n\n";
    for (const auto& s : violations) head += "- " + s + "\n";
  }
  return head + md;
}

}  // namespace lidarq::eval
