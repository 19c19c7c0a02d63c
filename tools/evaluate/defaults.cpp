// Choosing the defaults: for every sensor, every cell size of its sweep and every intensity
// variant (off; the paper's K*I; directional), the AUROC of clean against noisy frames, averaged
// over the noise models. The intensity variant is chosen once for all sensors (a default must
// not depend on which sensor the study happened to include), the cell per sensor.

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "study.hpp"

namespace lidarq::eval {

namespace {

std::vector<Variant> intensity_variants() {
  std::vector<Variant> out{Variant{0, false, 1.0, IntensityMode::paper}};
  for (double k : {0.5, 1.0, 2.0}) out.push_back(Variant{0, true, k, IntensityMode::paper});
  for (double k : {0.5, 1.0, 2.0, 4.0}) out.push_back(Variant{0, true, k, IntensityMode::directional});
  return out;
}

}  // namespace

// Mean over noise models of AUROC(clean vs that model at every severity) for one sensor.
double mean_auroc(const Study& study, const std::string& sensor, const Variant& v) {
  std::vector<double> clean;
  std::map<std::string, std::vector<double>> noisy;
  for (const Eval& e : study.evals) {
    if (e.sensor != sensor || e.kind.starts_with("fp:")) continue;
    const double anomaly = -e.score(v);
    if (std::isnan(anomaly)) continue;
    (e.kind == "clean" ? clean : noisy[e.kind]).push_back(anomaly);
  }
  std::vector<double> a;
  for (const auto& [kind, scores] : noisy) a.push_back(auroc(scores, clean));
  return mean(a);
}

std::string choose_defaults(Study& study) {
  const auto variants = intensity_variants();
  std::string md =
      "Mean AUROC over the seven noise models (clean frames against each model at every "
      "severity, synthetic and real frames of the sensor together), per cell size (rows) and "
      "intensity variant (columns). γ_ref: the median intensity of the sensor's own clean "
      "frames.\n";
  // total[variant] = sum over sensors of the AUROC at the sensor's best cell for that variant
  std::vector<double> total(variants.size(), 0.0);
  std::map<std::string, std::vector<std::vector<double>>> table;  // sensor -> [cell][variant]
  for (const SensorSetup& s : study.sensors) {
    auto& t = table[s.preset.name];
    for (std::size_t c = 0; c < s.cells.size(); ++c) {
      t.emplace_back();
      for (Variant v : variants) {
        v.cell = static_cast<int>(c);
        t.back().push_back(mean_auroc(study, s.preset.name, v));
      }
    }
    for (std::size_t j = 0; j < variants.size(); ++j) {
      double best = 0;
      for (const auto& row : t) best = std::max(best, row[j]);
      total[j] += best;
    }
  }
  // The best variant, except that a default only moves for a real gain: among the variants
  // within 0.01 (summed over sensors: 0.01 per sensor on average) of the best, the one with k
  // closest to the documented default k = 1, then the better one.
  const double top = *std::max_element(total.begin(), total.end());
  const double margin = 0.01 * static_cast<double>(study.sensors.size());
  std::size_t best_variant = 0;
  bool found = false;
  for (std::size_t j = 0; j < variants.size(); ++j) {
    if (total[j] < top - margin) continue;
    const double dk = std::abs(variants[j].k - 1.0), best_dk = std::abs(variants[best_variant].k - 1.0);
    if (!found || dk < best_dk || (dk == best_dk && total[j] > total[best_variant])) best_variant = j;
    found = true;
  }
  study.chosen = variants[best_variant];

  for (const SensorSetup& s : study.sensors) {
    const auto& t = table[s.preset.name];
    md += fmt::format("\n**{}** ({}×{} image, γ_ref {:.3g} synthetic{}):\n\n| cell |",
                      s.preset.name, s.preset.geometry.rows, s.preset.geometry.cols, s.gamma_ref,
                      s.real_folder.empty() ? "" : fmt::format(", {:.3g} {}", s.real_gamma_ref, s.real_folder));
    for (const Variant& v : variants) md += " " + v.name() + " |";
    md += "\n|---|";
    for (std::size_t j = 0; j < variants.size(); ++j) md += "---|";
    md += "\n";
    std::size_t best_cell = 0;
    for (std::size_t c = 0; c < t.size(); ++c) {
      if (t[c][best_variant] > t[best_cell][best_variant]) best_cell = c;
      md += fmt::format("| {}×{}{} |", s.cells[c].first, s.cells[c].second,
                        c == 0 ? " (preset)" : "");
      for (double a : t[c]) md += fmt::format(" {:.3f} |", a);
      md += "\n";
    }
    // Keep the preset's cell unless another is clearly better: a difference inside what
    // four scenes can resolve is not a reason to change a default users already rely on.
    if (t[best_cell][best_variant] < t[0][best_variant] + 0.01) best_cell = 0;
    study.chosen_cell[s.preset.name] = static_cast<int>(best_cell);
    md += fmt::format("\nChosen cell for {}: **{}×{}**.\n", s.preset.name,
                      s.cells[best_cell].first, s.cells[best_cell].second);
  }
  md += "\nMean over sensors, each at its best cell:\n\n| variant | mean AUROC |\n|---|---|\n";
  for (std::size_t j = 0; j < variants.size(); ++j)
    md += fmt::format("| {} | {:.3f} |\n", variants[j].name(), total[j] / study.sensors.size());
  md += fmt::format("\nChosen intensity variant: **{}** (the best, or within 0.01 of the best with "
                    "k nearer the previous default k = 1; a default moves only for a real "
                    "gain).\n",
                    study.chosen.name());
  return md;
}

}  // namespace lidarq::eval
