// Real weather: the labelled WADS snow frame with and without its snow, I per cell against the
// share of snow in the cell, and the RADIATE fog sequence over time.

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>

#include <fmt/format.h>

#include "lidarq/labels.hpp"
#include "study.hpp"

namespace lidarq::eval {

namespace {

constexpr uint32_t kFallingSnow = 110, kAccumulatedSnow = 111;

PointCloud keep_if(const PointCloud& c, const std::function<bool(uint32_t)>& keep) {
  PointCloud out;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!keep(c.label[i])) continue;
    out.push_back(c.x[i], c.y[i], c.z[i], c.intensity[i]);
    out.label.push_back(c.label[i]);
  }
  return out;
}

Variant off() { return Variant{0, false, 1.0, IntensityMode::paper}; }

}  // namespace

std::string real_snow(Study& study) {
  const auto dir = study.data / "wads_snow_sample";
  auto cloud = read_real(dir / "sample.bin");
  if (!cloud) return "WADS frame not read: " + cloud.error().message + "\n";
  if (auto ok = attach_labels(*cloud, (dir / "sample.label").string()); !ok)
    return "WADS labels not read: " + ok.error().message + "\n";
  auto made = sensor_setup("wads");
  if (!made) return made.error().message + "\n";
  SensorSetup wads = std::move(made).value();
  auto is_snow = [](uint32_t l) { return l == kFallingSnow || l == kAccumulatedSnow; };
  std::vector<double> clear_intensity;
  for (std::size_t i = 0; i < cloud->size(); ++i)
    if (!is_snow(cloud->label[i])) clear_intensity.push_back(cloud->intensity[i]);
  wads.gamma_ref = median(clear_intensity);

  struct Version {
    std::string name;
    PointCloud cloud;
  };
  std::vector<Version> versions;
  versions.push_back({"as recorded (with snow)", *cloud});
  versions.push_back({"without falling snow (110)",
                      keep_if(*cloud, [](uint32_t l) { return l != kFallingSnow; })});
  versions.push_back({"without any snow (110, 111)", keep_if(*cloud, [&](uint32_t l) { return !is_snow(l); })});

  const Variant chosen = study.chosen_for("wads");
  std::vector<Variant> variants = {off()};
  for (double k : {1.0, 2.0, 4.0, 8.0}) variants.push_back(Variant{0, true, k, IntensityMode::paper});
  for (double k : {1.0, 2.0, 4.0}) variants.push_back(Variant{0, true, k, IntensityMode::directional});
  if (std::none_of(variants.begin(), variants.end(), [&](const Variant& v) {
        return v.intensity == chosen.intensity && v.k == chosen.k && v.mode == chosen.mode;
      }))
    variants.push_back(chosen);
  std::string md = fmt::format(
      "`wads_snow_sample/sample.bin` ({} points, {} falling snow, {} accumulated snow), "
      "`--sensor wads`, cells {}×{}, γ_ref = {:g} (median intensity of the non-snow points).\n\n"
      "| variant |",
      cloud->size(),
      std::count(cloud->label.begin(), cloud->label.end(), kFallingSnow),
      std::count(cloud->label.begin(), cloud->label.end(), kAccumulatedSnow), wads.cells[0].first,
      wads.cells[0].second, wads.gamma_ref);
  std::vector<Eval> evals;
  for (const auto& version : versions) {
    auto e = evaluate(study, wads, version.cloud, wads.gamma_ref, false);
    if (!e) return md + e.error().message + "\n";
    md += fmt::format(" {} ({} points) |", version.name, version.cloud.size());
    evals.push_back(std::move(e).value());
  }
  md += " ordered right? |\n|---|---|---|---|---|\n";
  // A lower score is more anomalous: right when the recorded frame scores below both versions
  // without snow.
  for (const auto& v : variants) {
    md += "| " + v.name() + " |";
    for (const Eval& e : evals) md += fmt::format(" {:.4f} |", e.score(v));
    const bool right = evals[0].score(v) < evals[1].score(v) && evals[0].score(v) < evals[2].score(v);
    md += right ? " yes |\n" : " **no** |\n";
  }

  // Per cell: the share of the cell's pixels whose winning (nearest) point is snow. Projected
  // with the snow flag as intensity, each cell's mean intensity is exactly that share.
  PointCloud flag = *cloud;
  for (std::size_t i = 0; i < flag.size(); ++i) flag.intensity[i] = is_snow(flag.label[i]) ? 1.0f : 0.0f;
  auto flagged = evaluate(study, wads, flag, 1.0, false);
  if (!flagged) return md + flagged.error().message + "\n";
  const FrameScore& f = evals[0].by_cell[0];
  const FrameScore& share = flagged->by_cell[0];
  std::vector<double> x, y;
  for (std::size_t c = 0; c < f.n.size(); ++c) {
    if (f.n[c] < 3) continue;
    x.push_back(share.mean_intensity[c]);
    y.push_back(f.moran[c]);
  }
  double snowy_i = 0, clear_i = 0;
  int snowy = 0, clear = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (x[i] >= 0.5) snowy_i += y[i], ++snowy;
    if (x[i] < 0.05) clear_i += y[i], ++clear;
  }
  md += fmt::format(
      "\nPer cell (cells with n ≥ 3: {}): correlation of I with the share of snow pixels, "
      "Pearson **{:.3f}**, Spearman **{:.3f}**. Mean I of cells at least half snow ({} cells): "
      "{:.3f}; of cells under 5% snow ({} cells): {:.3f}.\n\n",
      x.size(), pearson(x, y), spearman(x, y), snowy, snowy ? snowy_i / snowy : NAN, clear,
      clear ? clear_i / clear : NAN);
  plot::LinePlot p;
  p.title = "WADS: Moran's I of a cell vs the share of its pixels that are snow";
  p.x_label = "share of the cell's pixels that are snow (110, 111)";
  p.y_label = "Moran's I of the cell";
  p.series.push_back(plot::Series{"cells (8x64)", x, y, palette(0), true});
  md += save_plot(study, "eval_wads_snow_cells.png", p);
  return md;
}

std::string real_fog(Study& study) {
  const auto files = files_in(study.data / "radiate_fog_hdl32" / "velo_lidar", ".csv");
  if (files.empty()) return "RADIATE frames not found.\n";
  const SensorSetup& hdl32 = study.sensor("hdl32");
  SensorSetup setup = hdl32;
  const Variant chosen = study.chosen_for("hdl32");
  setup.cells = {hdl32.cells[static_cast<std::size_t>(chosen.cell)]};
  Variant v_chosen = chosen, v_off = off();
  v_chosen.cell = 0;
  // γ_ref: RADIATE has no clear frames here, so the nuScenes HDL-32E's median stands in for it
  // (another unit of the same model; RADIATE's intensities reach 140, nuScenes' 255).
  const double gamma = hdl32.real_gamma_ref;
  std::vector<double> t, s_off, s_chosen, near_share;
  for (std::size_t i = 0; i < files.size(); ++i) {
    auto cloud = read_real(files[i]);
    if (!cloud) return cloud.error().message + "\n";
    auto e = evaluate(study, setup, *cloud, gamma, false);
    if (!e) return e.error().message + "\n";
    t.push_back(static_cast<double>(i) / 10.0);
    s_off.push_back(e->score(v_off));
    s_chosen.push_back(e->score(v_chosen));
    std::size_t near = 0;
    for (std::size_t p = 0; p < cloud->size(); ++p)
      near += std::hypot(cloud->x[p], cloud->y[p], cloud->z[p]) < 3.0;
    near_share.push_back(static_cast<double>(near) / static_cast<double>(cloud->size()));
  }
  // The clean references on the same cell: nuScenes (real) and the synthetic hdl32 frames.
  std::vector<double> clean_real_off, clean_real_chosen, clean_syn_off;
  for (const Eval& e : study.evals) {
    if (e.sensor != "hdl32" || e.kind != "clean") continue;
    Variant a = v_off, b = chosen;
    a.cell = chosen.cell;
    (e.real ? clean_real_off : clean_syn_off).push_back(e.score(a));
    if (e.real) clean_real_chosen.push_back(e.score(b));
  }
  std::string md = fmt::format(
      "`radiate_fog_hdl32/velo_lidar/*.csv`: {} frames at 10 Hz of real fog, `--sensor hdl32` "
      "(rows from rings), cells {}×{}. {:.0f}% of the points lie within 3 m (backscatter and the "
      "vehicle's body).\n\n"
      "| | I (multiplier off) | {} (γ_ref {:g}, from nuScenes) |\n|---|---|---|\n"
      "| RADIATE fog, mean (min…max) over frames | {:.3f} ({:.3f}…{:.3f}) | {:.3f} ({:.3f}…{:.3f}) |\n"
      "| nuScenes clear (real) | {:.3f} | {:.3f} |\n"
      "| synthetic hdl32 clear, mean of {} scenes | {:.3f} | |\n\n",
      files.size(), setup.cells[0].first, setup.cells[0].second, 100 * mean(near_share),
      chosen.name(), gamma, mean(s_off), *std::min_element(s_off.begin(), s_off.end()),
      *std::max_element(s_off.begin(), s_off.end()), mean(s_chosen),
      *std::min_element(s_chosen.begin(), s_chosen.end()),
      *std::max_element(s_chosen.begin(), s_chosen.end()), mean(clean_real_off),
      mean(clean_real_chosen), clean_syn_off.size(), mean(clean_syn_off));
  plot::LinePlot p;
  p.title = "RADIATE fog (HDL-32E): frame score over time";
  p.x_label = "time (s)";
  p.y_label = "frame score";
  p.series.push_back(plot::Series{"I (multiplier off)", t, s_off, palette(0), false});
  p.series.push_back(plot::Series{chosen.name(), t, s_chosen, palette(1), false});
  p.hlines.push_back(plot::HLine{mean(clean_real_off), "nuScenes clear, I", palette(0)});
  p.hlines.push_back(plot::HLine{mean(clean_real_chosen), "nuScenes clear, " + chosen.name(), palette(1)});
  md += save_plot(study, "eval_radiate_fog.png", p);
  return md;
}

}  // namespace lidarq::eval
