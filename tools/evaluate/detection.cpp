// Detection quality (AUROC and ROC of the metric against the baselines per noise model, the
// paper's CDF and threshold pictures) and the known false-positive scenes.

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>

#include <fmt/format.h>

#include "study.hpp"

namespace lidarq::eval {

namespace {

// A way to turn a frame into "higher = more anomalous".
struct Method {
  std::string name;
  std::function<double(const Eval&)> anomaly;
};

std::vector<Method> methods(const Study& study, const std::string& sensor) {
  const Variant chosen = study.chosen_for(sensor);
  Variant off = chosen, paper = chosen;
  off.intensity = false;
  paper.intensity = true;
  paper.mode = IntensityMode::paper;
  paper.k = 1.0;
  std::vector<Method> out{
      {"lidarq " + chosen.name(), [chosen](const Eval& e) { return -e.score(chosen); }},
      {"lidarq I only", [off](const Eval& e) { return -e.score(off); }},
      {"lidarq K*I paper k=1", [paper](const Eval& e) { return -e.score(paper); }}};
  for (Baseline b : baselines()) {
    if (b == Baseline::ror_removed) continue;  // DROR is its better-known refinement
    out.push_back({to_string(b), [b](const Eval& e) { return e.baselines.anomaly_score(b); }});
  }
  return out;
}

struct Split {
  std::vector<const Eval*> clean;
  std::map<std::string, std::vector<const Eval*>> noisy;
};

Split split(const Study& study, const std::string& sensor) {
  Split s;
  for (const Eval& e : study.evals) {
    if (e.sensor != sensor || e.kind.starts_with("fp:")) continue;
    if (e.kind == "clean") s.clean.push_back(&e);
    else s.noisy[e.kind].push_back(&e);
  }
  return s;
}

std::vector<double> apply(const Method& m, const std::vector<const Eval*>& evals) {
  std::vector<double> out;
  for (const Eval* e : evals) {
    const double a = m.anomaly(*e);
    if (!std::isnan(a)) out.push_back(a);
  }
  return out;
}

std::vector<const Eval*> all_noisy(const Split& s) {
  std::vector<const Eval*> out;
  for (const auto& [k, v] : s.noisy) out.insert(out.end(), v.begin(), v.end());
  return out;
}

}  // namespace

std::string detection_quality(Study& study) {
  std::string md;
  for (const SensorSetup& sensor : study.sensors) {
    const std::string name = sensor.preset.name;
    const Split s = split(study, name);
    const auto ms = methods(study, name);
    md += fmt::format("\n### {} ({} clean frames{}; each model at {} severities on each)\n\n",
                      name, s.clean.size(),
                      sensor.real_folder.empty() ? ", synthetic" : ", synthetic and " + sensor.real_folder,
                      study.severities().size());
    md += "AUROC, clean against the model (1 = perfect, 0.5 = chance, < 0.5 = the wrong way):\n\n| model |";
    for (const auto& m : ms) md += " " + m.name + " |";
    md += "\n|---|";
    for (std::size_t i = 0; i < ms.size(); ++i) md += "---|";
    md += "\n";
    auto row = [&](const std::string& label, const std::vector<const Eval*>& pos,
                   const std::vector<const Eval*>& neg) {
      md += "| " + label + " |";
      std::vector<double> a;
      for (const auto& m : ms) a.push_back(auroc(apply(m, pos), apply(m, neg)));
      const double best = *std::max_element(a.begin(), a.end());
      for (double x : a) md += x == best ? fmt::format(" **{:.3f}** |", x) : fmt::format(" {:.3f} |", x);
      md += "\n";
    };
    for (const auto& [kind, evals] : s.noisy) row(kind, evals, s.clean);
    const auto noisy = all_noisy(s);
    row("all models", noisy, s.clean);
    std::vector<const Eval*> strong;
    for (const Eval* e : noisy)
      if (e->severity >= 0.5) strong.push_back(e);
    row("all models, s ≥ 0.5", strong, s.clean);

    // ROC of every method against all noise, the paper's CDF and threshold pictures.
    plot::LinePlot roc;
    roc.title = name + ": ROC, clean vs every noise model and severity";
    roc.x_label = "false-positive rate (clean frames flagged)";
    roc.y_label = "true-positive rate";
    for (std::size_t i = 0; i < ms.size(); ++i) {
      plot::Series series;
      series.label = ms[i].name;
      series.color = palette(i);
      roc_curve(apply(ms[i], noisy), apply(ms[i], s.clean), series.x, series.y);
      roc.series.push_back(std::move(series));
    }
    md += "\n" + save_plot(study, "eval_roc_" + name + ".png", roc);

    const Method& lidarq = ms[0];
    plot::LinePlot cdf;
    cdf.title = name + ": CDF of frame scores, clean vs noisy (" + study.chosen.name() + ")";
    cdf.x_label = "frame score";
    cdf.y_label = "fraction of frames with a lower score";
    auto add_cdf = [&](const std::string& label, const std::vector<const Eval*>& evals, std::size_t c) {
      std::vector<double> v = apply(lidarq, evals);
      for (double& x : v) x = -x;
      std::sort(v.begin(), v.end());
      plot::Series series{label, {}, {}, palette(c), false};
      for (std::size_t i = 0; i < v.size(); ++i) {
        series.x.push_back(v[i]);
        series.y.push_back(static_cast<double>(i + 1) / static_cast<double>(v.size()));
      }
      cdf.series.push_back(std::move(series));
    };
    add_cdf("clean", s.clean, 0);
    std::size_t c = 1;
    for (const auto& [kind, evals] : s.noisy) add_cdf(kind, evals, c++);
    md += save_plot(study, "eval_cdf_" + name + ".png", cdf);

    // Flag a frame when its score is below t: kept true positives = noisy frames flagged,
    // filtered false positives = clean frames not flagged.
    plot::LinePlot thr;
    thr.title = name + ": kept true positives / filtered false positives vs threshold";
    thr.x_label = "threshold on the frame score (flag below)";
    thr.y_label = "fraction";
    std::vector<double> pos = apply(lidarq, noisy), neg = apply(lidarq, s.clean);
    plot::Series kept{"kept true positives (noisy flagged)", {}, {}, palette(3), false};
    plot::Series filtered{"filtered false positives (clean passed)", {}, {}, palette(2), false};
    double lo = 1e9, hi = -1e9;
    for (double x : pos) lo = std::min(lo, -x), hi = std::max(hi, -x);
    for (double x : neg) lo = std::min(lo, -x), hi = std::max(hi, -x);
    for (int i = 0; i <= 200; ++i) {
      const double t = lo + (hi - lo) * i / 200.0;
      auto frac = [t](const std::vector<double>& v, bool below) {
        return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double a) {
                 return below ? -a < t : -a >= t;
               })) / static_cast<double>(v.size());
      };
      kept.x.push_back(t);
      kept.y.push_back(frac(pos, true));
      filtered.x.push_back(t);
      filtered.y.push_back(frac(neg, false));
    }
    thr.series = {kept, filtered};
    md += save_plot(study, "eval_threshold_" + name + ".png", thr);
  }
  return md;
}

std::string false_positives(Study& study) {
  std::string md =
      "Each scene of the detection study (seeds as above) with one element the paper names as "
      "a source of false positives added. The threshold is the 5th percentile of the sensor's "
      "clean synthetic scores (5% of clean frames flagged); the last columns give the mean "
      "score of noisy frames at s = 0.25 for comparison.\n\n"
      "| sensor | clean (min…max) | threshold | close vehicle | power lines | vegetation | "
      "rain905 0.25 | snow 0.25 | emi 0.25 |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const SensorSetup& sensor : study.sensors) {
    const std::string name = sensor.preset.name;
    const Variant v = study.chosen_for(name);
    std::vector<double> clean;
    std::map<std::string, std::vector<double>> at025;
    for (const Eval& e : study.evals) {
      if (e.sensor != name || e.real) continue;
      if (e.kind == "clean") clean.push_back(e.score(v));
      else if (std::abs(e.severity - 0.25) < 1e-9) at025[e.kind].push_back(e.score(v));
    }
    std::vector<double> sorted = clean;
    std::sort(sorted.begin(), sorted.end());
    const double threshold = sorted[static_cast<std::size_t>(0.05 * (sorted.size() - 1))];
    md += fmt::format("| {} | {:.3f} ({:.3f}…{:.3f}) | {:.3f} |", name, mean(clean), sorted.front(),
                      sorted.back(), threshold);
    for (const std::string& fp : false_positive_scenes()) {
      std::vector<double> scores;
      for (uint64_t seed : study.seeds()) {
        auto cloud = synthetic_frame(sensor.preset, false_positive_scene(fp, seed), seed);
        if (!cloud) return md + "\n" + cloud.error().message + "\n";
        auto e = evaluate(study, sensor, *cloud, sensor.gamma_ref, false);
        if (!e) return md + "\n" + e.error().message + "\n";
        scores.push_back(e->score(v));
        e->source = fmt::format("synthetic seed {}", seed);
        e->kind = "fp:" + fp;
        study.evals.push_back(std::move(e).value());
      }
      const auto flagged = std::count_if(scores.begin(), scores.end(), [&](double x) { return x < threshold; });
      md += fmt::format(" {:.3f} ({} of {} flagged) |", mean(scores), flagged, scores.size());
    }
    for (const char* k : {"rain905", "snow", "emi"}) md += fmt::format(" {:.3f} |", mean(at025[k]));
    md += "\n";
    std::cerr << "  false positives: " << name << " done\n";
  }
  return md;
}

}  // namespace lidarq::eval
