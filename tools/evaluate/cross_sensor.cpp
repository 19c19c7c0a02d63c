// Cross-sensor: what "normal" is for each real unit under its preset (`lidarq calibrate`'s
// statistics), what a threshold calibrated on one unit does on another, calibrate-then-judge on
// the labelled WADS frame and the RADIATE fog drive, the noise models at calibrated thresholds,
// and whether a per-sensor normalisation is needed.

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>

#include <fmt/format.h>

#include "lidarq/calibration.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/labels.hpp"
#include "study.hpp"

namespace lidarq::eval {

namespace {

constexpr uint32_t kFallingSnow = 110, kAccumulatedSnow = 111;

// A unit's nominal frames: recordings, each seen at several azimuth rotations.
struct Unit {
  std::string name;     // "KITTI HDL-64E"
  std::string preset;   // its --sensor
  bool by_ring = false;  // --rows-from ring
  std::vector<PointCloud> scenes;
  std::vector<RangeImage> images;  // sensor-native frames (packet captures)
  int rotations = 1;
  FrameSetup setup;
  std::vector<FrameScore> frames;  // scored with the multiplier off
  double gamma_ref = NAN;
  std::vector<double> scores;  // under gamma_ref
  std::optional<Calibration> calibration;
};

/// A unit before calibration: what it is and its scenes.
Unit make_unit(std::string name, std::string preset, bool by_ring, std::vector<PointCloud> scenes,
               int rotations) {
  Unit u;
  u.name = std::move(name);
  u.preset = std::move(preset);
  u.by_ring = by_ring;
  u.scenes = std::move(scenes);
  u.rotations = rotations;
  return u;
}

// The cloud turned about the vertical axis: the same scene with the sensor facing elsewhere.
// Its cells cut the scene at other places, which is all the variety one recording can give.
PointCloud rotated(const PointCloud& c, double deg) {
  PointCloud r = c;
  const double a = deg * std::numbers::pi / 180.0, ca = std::cos(a), sa = std::sin(a);
  for (std::size_t i = 0; i < c.size(); ++i) {
    r.x[i] = static_cast<float>(ca * c.x[i] - sa * c.y[i]);
    r.y[i] = static_cast<float>(sa * c.x[i] + ca * c.y[i]);
  }
  return r;
}

PointCloud without(const PointCloud& c, const std::function<bool(uint32_t)>& drop) {
  PointCloud out;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (drop(c.label[i])) continue;
    out.push_back(c.x[i], c.y[i], c.z[i], c.intensity[i]);
    out.label.push_back(c.label[i]);
  }
  return out;
}

Result<FrameSetup> preset_setup(const std::string& preset, bool by_ring) {
  SetupRequest r;
  r.flags.sensor = preset;
  if (by_ring) r.flags.rows_from = RowsFrom::ring;
  return make_frame_setup(r);
}

// A native image turned about the vertical axis: its columns shifted circularly by `shift`.
RangeImage rolled(const RangeImage& im, int shift) {
  RangeImage r = im;
  const std::size_t cols = static_cast<std::size_t>(im.cols());
  for (std::size_t u = 0; u < static_cast<std::size_t>(im.rows()); ++u)
    for (std::size_t v = 0; v < cols; ++v) {
      const std::size_t to = u * cols + (v + static_cast<std::size_t>(shift)) % cols;
      r.range[to] = im.range[u * cols + v];
      r.intensity[to] = im.intensity[u * cols + v];
    }
  return r;
}

// The frames of a packet capture, read as `lidarq score --sensor PRESET CAPTURE` reads them.
Result<std::vector<RangeImage>> capture_images(const std::filesystem::path& path, const std::string& preset) {
  auto setup = preset_setup(preset, false);
  if (!setup) return setup.error();
  auto source = open_frame_source(path.string(), *setup);
  if (!source) return source.error();
  std::vector<RangeImage> images;
  while (auto next = (*source)->next()) {
    if (!*next) return next->error();
    auto* image = std::get_if<RangeImage>(&(*next)->frame);
    if (!image) return fail(Errc::internal, path.string() + ": a capture frame is not a range image");
    images.push_back(std::move(*image));
  }
  if (images.empty()) return fail(Errc::parse, path.string() + ": no frames");
  return images;
}

// "OS-1-128_v2.3.0_1024x10_lb_n3.pcap" -> {"OS-1-128", "os1-128"}: the unit and its preset.
std::pair<std::string, std::string> ouster_unit_of(const std::string& file) {
  const std::string model = file.substr(0, file.find('_'));  // OS-1-128, OS-2-32-U0
  const std::size_t dash = model.find('-', 5);
  const std::string beams = model.substr(5, dash == std::string::npos ? std::string::npos : dash - 5);
  return {model, "os" + model.substr(3, 1) + "-" + beams};
}

Result<FrameScore> score_cloud(Study& study, const PointCloud& cloud, const FrameSetup& setup,
                               const MetricConfig& config) {
  auto image = frame_image(cloud, setup);
  if (!image) return image.error();
  return study.scorer->score(image->image, config);
}

// γ_ref as `lidarq calibrate` finds it (the median cell mean intensity), then the scores
// under it and the calibration at 1 % and 5 % where there are enough frames.
Status calibrate_unit(Study& study, Unit& u) {
  auto setup = preset_setup(u.preset, u.by_ring);
  if (!setup) return setup.error();
  u.setup = *setup;
  MetricConfig off = u.setup.metric;
  off.gamma_ref.reset();
  std::vector<double> cells;
  for (const auto& scene : u.scenes)
    for (int j = 0; j < u.rotations; ++j) {
      // Off the column grid (0.37 deg) so no two rotations cut the scene alike.
      auto f = score_cloud(study, rotated(scene, 360.0 * j / u.rotations + 0.37 * (j > 0)), u.setup, off);
      if (!f) return f.error();
      for (double m : f->mean_intensity)
        if (std::isfinite(m)) cells.push_back(m);
      u.frames.push_back(std::move(f).value());
    }
  for (const auto& image : u.images)
    for (int j = 0; j < u.rotations; ++j) {
      // Off the cell grid (+3 columns) for the same reason.
      const int shift = (image.cols() * j / u.rotations + 3 * (j > 0)) % image.cols();
      auto f = frame_image(rolled(image, shift), u.setup);
      if (!f) return f.error();
      auto s = study.scorer->score(f->image, off);
      if (!s) return s.error();
      for (double m : s->mean_intensity)
        if (std::isfinite(m)) cells.push_back(m);
      u.frames.push_back(std::move(s).value());
    }
  std::sort(cells.begin(), cells.end());
  u.gamma_ref = percentile_of_sorted(cells, 50);
  u.setup.metric.gamma_ref = u.gamma_ref;
  for (const auto& f : u.frames)
    if (auto s = rescore(f, u.setup.metric)) u.scores.push_back(*s);
  std::vector<double> rates;
  for (double r : {0.01, 0.05})
    if (u.scores.size() >= frames_needed(r)) rates.push_back(r);
  auto c = calibrate_scores(u.scores, rates);
  if (!c) return c.error();
  c->model = u.preset;
  u.calibration = *c;
  return {};
}

double share_below(const std::vector<double>& v, double t) {
  if (v.empty()) return NAN;
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double s) { return s < t; })) /
         static_cast<double>(v.size());
}

std::string pct(double share) { return std::isfinite(share) ? fmt::format("{:.0f} %", 100 * share) : "–"; }

std::optional<double> threshold_at(const Calibration& c, double rate) {
  for (std::size_t i = 0; i < c.fpr.size(); ++i)
    if (std::abs(c.fpr[i] - rate) < 1e-12) return c.thresholds[i];
  return std::nullopt;
}

std::string threshold_text(const Calibration& c, double rate) {
  auto t = threshold_at(c, rate);
  return t ? fmt::format("{:.4f}", *t) : fmt::format("– (< {} frames)", frames_needed(rate));
}

// One frame judged against a unit's calibration: "score 0.385, percentile 0, z −74, level 2".
std::string judged(const Unit& u, std::optional<double> score) {
  auto rule = make_verdict_rule(u.calibration, std::nullopt);
  if (!rule || !*rule || !score) return "–";
  const Verdict v = verdict(**rule, FrameStatus::ok, *score);
  return fmt::format("{:.4f} (percentile {:.0f}, z {:.1f}, level {} {})", *score, v.percentile.value_or(NAN),
                     v.z_score.value_or(NAN), static_cast<int>(v.level), to_string(v.level));
}

}  // namespace

std::string cross_sensor(Study& study) {
  const auto& data = study.data;
  const int rotations = study.quick ? 20 : 100;
  std::vector<Unit> units;
  std::string md;
  // The recordings.
  std::vector<PointCloud> kitti;
  for (const auto& f : files_in(data / "kitti_hdl64", ".bin")) {
    auto c = read_real(f);
    if (!c) return c.error().message + "\n";
    kitti.push_back(std::move(c).value());
  }
  const auto nuscenes_files = files_in(data / "nuscenes_hdl32", ".pcd.bin");
  if (nuscenes_files.empty()) return "nuScenes frame not found\n";
  auto nuscenes = read_real(nuscenes_files.front());
  if (!nuscenes) return nuscenes.error().message + "\n";
  auto wads = read_real(data / "wads_snow_sample" / "sample.bin");
  if (!wads) return wads.error().message + "\n";
  if (auto ok = attach_labels(*wads, (data / "wads_snow_sample" / "sample.label").string()); !ok)
    return ok.error().message + "\n";
  auto is_snow = [](uint32_t l) { return l == kFallingSnow || l == kAccumulatedSnow; };
  const PointCloud wads_clear = without(*wads, is_snow);

  units.push_back(make_unit("KITTI HDL-64E", "hdl64", false, kitti, study.quick ? 4 : 17));
  units.push_back(make_unit("nuScenes HDL-32E", "hdl32", true, {*nuscenes}, rotations));
  units.push_back(make_unit("WADS 64-beam, snow removed", "wads", false, {wads_clear}, rotations));
  units.push_back(make_unit("WADS 64-beam, snow removed, hdl64 preset (wrong)", "hdl64", false, {wads_clear}, rotations));
  // The Ouster units: each capture's frames (1 or 3) as the sensor's own image.
  for (const auto& f : files_in(data / "ouster_pcaps", ".pcap")) {
    auto [model, preset] = ouster_unit_of(f.filename().string());
    auto images = capture_images(f, preset);
    if (!images) return images.error().message + "\n";
    const int n = static_cast<int>(images->size());
    Unit u = make_unit("Ouster " + model, preset, false, {}, (rotations + n - 1) / n);
    u.images = std::move(images).value();
    units.push_back(std::move(u));
  }
  for (auto& u : units)
    if (auto ok = calibrate_unit(study, u); !ok) return u.name + ": " + ok.error().message + "\n";

  md += fmt::format(
      "What \"normal\" is differs by unit, so thresholds come from each unit's own nominal "
      "frames (`lidarq calibrate`). The data holds few clear recordings (6 KITTI frames, 1 "
      "nuScenes, 1 WADS frame whose snow is labelled, 8 frames of six Ouster units), so each recording is also seen turned "
      "about the vertical axis ({} rotations of the single frames, {} of each KITTI frame, off "
      "the column grid): the cells then cut the scene elsewhere. That measures how much a score "
      "moves with where the cells fall, **not** how much it moves from street to street; a real "
      "calibration needs hundreds of frames of the places the vehicle drives. Setup: each "
      "unit's preset (`--sensor`, rows from rings for the HDL-32E), its own cell, "
      "directional k = 1, γ_ref = the median cell mean intensity of its nominal frames (what "
      "`calibrate` writes); thresholds midway between order statistics (lidarq/calibration.hpp).\n\n",
      rotations, study.quick ? 4 : 17);
  md += "### Nominal score distribution per unit\n\n"
        "| unit | preset | frames (recordings × rotations) | γ_ref | median | MAD | p1 | p5 | min … max | threshold at 1 % | threshold at 5 % |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& u : units) {
    const Calibration& c = *u.calibration;
    md += fmt::format("| {} | `{}`{} | {} ({} × {}) | {:.4g} | {:.4f} | {:.4f} | {:.4f} | {:.4f} | {:.4f} … {:.4f} | {} | {} |\n",
                      u.name, u.preset, u.by_ring ? " (ring)" : "", c.frames, u.scenes.size() + u.images.size(), u.rotations,
                      u.gamma_ref, c.median, c.mad, c.quantiles[1], c.quantiles[5], c.quantiles.front(),
                      c.quantiles.back(), threshold_text(c, 0.01), threshold_text(c, 0.05));
  }
  md += fmt::format(
      "\nThe Ouster units are the six captures of `ouster_pcaps/` (one frame each, three for the "
      "OS-1-128), read as `lidarq score --sensor PRESET CAPTURE` reads them: the sensor's own "
      "destaggered image, intensity from `signal`, each image turned by shifting its columns "
      "({} units in all).\n\n",
      units.size());

  // A threshold carried from one unit to another.
  md += "### A threshold calibrated on one unit, used on another\n\n"
        "Share of the column unit's nominal frames scoring below the row unit's 5 % threshold "
        "(the false-alarm rate the row unit's calibration promises is 5 %; each column scored "
        "under its own preset and γ_ref):\n\n| calibrated on \\ frames of |";
  for (const auto& u : units) md += " " + u.name + " |";
  md += "\n|---|";
  for (std::size_t i = 0; i < units.size(); ++i) md += "---|";
  md += "\n";
  for (const auto& a : units) {
    auto t = threshold_at(*a.calibration, 0.05);
    md += "| " + a.name + " |";
    for (const auto& b : units) md += " " + (t ? pct(share_below(b.scores, *t)) : "–") + " |";
    md += "\n";
  }
  // The normalised alternative: each unit's z-score against its own median and MAD, one z.
  md += "\nThe same with a calibrated z-score, (score − median) / (1.4826 MAD) of each unit's "
        "own calibration, and one fleet-wide z threshold of −3:\n\n| unit | MAD | median − 3·1.4826 MAD | nominal frames below z = −3 |\n|---|---|---|---|\n";
  for (const auto& u : units) {
    const Calibration& c = *u.calibration;
    const double t = c.median - 3 * 1.4826 * c.mad;
    md += fmt::format("| {} | {:.4f} | {:.4f} | {} |\n", u.name, c.mad, t, pct(share_below(u.scores, t)));
  }

  // The decision, from the two tables above.
  double lo = INFINITY, hi = -INFINITY, widest = 0, worst_carry = 0;
  for (const auto& u : units) {
    lo = std::min(lo, u.calibration->median);
    hi = std::max(hi, u.calibration->median);
    widest = std::max(widest, u.calibration->mad);
    for (const auto& b : units)
      if (auto t = threshold_at(*u.calibration, 0.05); t && &b != &u)
        worst_carry = std::max(worst_carry, share_below(b.scores, *t));
  }
  md += fmt::format(
      "\n**Normalisation: decided from these tables.** The units' nominal medians span {:.3f} … "
      "{:.3f}, {:.0f}× the widest MAD ({:.4f}): a raw threshold does not carry from one unit to "
      "another (carried, it flags up to {} of the other unit's nominal frames, or none of them). "
      "So the threshold must be per unit, which is what `lidarq calibrate` gives: with its "
      "thresholds no further normalisation is needed to decide a frame. What raw scores cannot "
      "do is compare units on one scale (a fleet dashboard, one alert rule for mixed sensors), so "
      "records with a calibration also carry the calibrated z-score, `z_score` = (score − "
      "median) / (1.4826 MAD); with one z threshold each unit's nominal frames are flagged at "
      "about the same rate (the table above). Caution: these MADs come from rotations of one "
      "scene per unit, so they understate street-to-street spread and a z of −3 here is not a "
      "validated false-alarm rate; the percentile and the per-unit thresholds are the verdict.\n",
      lo, hi, (hi - lo) / widest, widest, pct(worst_carry));

  // Calibrate, then judge.
  const Unit& wads_unit = units[2];
  const Unit& nus = units[1];
  md += "\n### Calibrate, then judge: WADS snow and RADIATE fog\n\n";
  auto wads_score = [&](const PointCloud& cloud) -> std::optional<double> {
    auto f = score_cloud(study, cloud, wads_unit.setup, wads_unit.setup.metric);
    return f ? f->score : std::nullopt;
  };
  md += fmt::format(
      "WADS, calibrated on its frame with the snow (labels 110, 111) removed ({} rotations; "
      "ERROR threshold {:.4f}, WARN {:.4f}), then each version of the frame scored and judged "
      "as `lidarq score --config` does:\n\n| frame | points | score (percentile, z, level) |\n|---|---|---|\n",
      wads_unit.rotations, wads_unit.calibration->thresholds.front(), wads_unit.calibration->thresholds.back());
  md += fmt::format("| as recorded (heavy snow) | {} | {} |\n", wads->size(), judged(wads_unit, wads_score(*wads)));
  const PointCloud no_falling = without(*wads, [](uint32_t l) { return l == kFallingSnow; });
  md += fmt::format("| without falling snow (110) | {} | {} |\n", no_falling.size(), judged(wads_unit, wads_score(no_falling)));
  md += fmt::format("| without any snow (the calibration frame, unrotated) | {} | {} |\n\n", wads_clear.size(),
                    judged(wads_unit, wads_score(wads_clear)));

  const auto fog_files = files_in(data / "radiate_fog_hdl32" / "velo_lidar", ".csv");
  std::vector<double> fog;
  int levels[4] = {0, 0, 0, 0};
  auto rule = make_verdict_rule(nus.calibration, std::nullopt);
  for (const auto& f : fog_files) {
    auto cloud = read_real(f);
    if (!cloud) return cloud.error().message + "\n";
    auto s = score_cloud(study, *cloud, nus.setup, nus.setup.metric);
    if (!s) return s.error().message + "\n";
    if (s->score) fog.push_back(*s->score);
    if (rule && *rule) ++levels[static_cast<int>(verdict(**rule, s->status, s->score).level)];
  }
  const double fog_median = median(fog);
  md += fmt::format(
      "RADIATE (HDL-32E, real fog, {} frames) judged against a calibration of **another "
      "HDL-32E unit**, nuScenes' clear frame ({} rotations, the same setup: `--sensor hdl32 "
      "--rows-from ring`, γ_ref {:.3g}; ERROR below {:.4f}, WARN below {:.4f}): fog scores "
      "{:.4f} … {:.4f} (median {:.4f}, percentile {:.0f} of the clear unit's); levels: {} OK, {} "
      "WARN, {} ERROR, {} STALE. RADIATE has no clear frames of its own here, so this is also "
      "the cross-unit case: part of the gap is fog, part is the unit (its intensity scale, 0–140 "
      "against nuScenes' 0–255, moves K).\n\n",
      fog.size(), nus.rotations, nus.gamma_ref, nus.calibration->thresholds.front(),
      nus.calibration->thresholds.back(), *std::min_element(fog.begin(), fog.end()),
      *std::max_element(fog.begin(), fog.end()), fog_median, nominal_percentile(*nus.calibration, fog_median),
      levels[0], levels[1], levels[2], levels[3]);

  // The noise models at KITTI's calibrated thresholds: true positives kept per model.
  const Unit& k = units[0];
  const auto t1 = threshold_at(*k.calibration, 0.01), t5 = threshold_at(*k.calibration, 0.05);
  if (t1 && t5) {
    md += fmt::format(
        "### The trade-off at calibrated thresholds (noise models on KITTI)\n\n"
        "The noisy KITTI frames of §2–3 (every model and severity), rescored under the KITTI "
        "calibration's γ_ref ({:.4g}), against its thresholds: the share of noisy frames "
        "flagged (true positives kept) and of nominal frames not flagged (false positives "
        "filtered). §3's threshold plots (`eval_threshold_hdl64.png`) draw the same trade-off "
        "over every threshold.\n\n"
        "| model | severity | frames | flagged at 1 % ({:.4f}) | flagged at 5 % ({:.4f}) |\n|---|---|---|---|---|\n",
        k.gamma_ref, *t1, *t5);
    std::map<std::pair<std::string, double>, std::vector<double>> noisy;
    for (const auto& e : study.evals) {
      if (e.sensor != "hdl64" || !e.real || e.kind == "clean" || e.kind.rfind("fp:", 0) == 0) continue;
      if (auto s = rescore(e.by_cell.at(0), k.setup.metric)) noisy[{e.kind, e.severity}].push_back(*s);
    }
    if (noisy.empty()) {
      // Run on its own (--only-cross-sensor): draw the noise here, on two KITTI frames, with
      // the sweeps' seeding (one stream per frame and kind, common across severities).
      auto preset = sensor_preset("hdl64");
      if (!preset) return md + preset.error().message + "\n";
      for (std::size_t i = 0; i < std::min<std::size_t>(2, kitti.size()); ++i)
        for (NoiseKind kind : noise_kinds())
          for (double sev : {0.05, 0.1, 0.25, 0.5, 1.0}) {
            const uint64_t seed = (i + 100) * 7919 + static_cast<uint64_t>(kind) * 101;
            auto cloud = add_noise(kitti[i], *preset, NoiseSpec{kind, sev}, seed);
            if (!cloud) return md + cloud.error().message + "\n";
            auto f = score_cloud(study, *cloud, k.setup, k.setup.metric);
            if (!f) return md + f.error().message + "\n";
            if (f->score) noisy[{to_string(kind), sev}].push_back(*f->score);
          }
    }
    for (const auto& [key, scores] : noisy)
      md += fmt::format("| {} | {:g} | {} | {} | {} |\n", key.first, key.second, scores.size(),
                        pct(share_below(scores, *t1)), pct(share_below(scores, *t5)));
    md += fmt::format("| nominal (KITTI rotations) | – | {} | {} | {} |\n\n", k.scores.size(),
                      pct(share_below(k.scores, *t1)), pct(share_below(k.scores, *t5)));
  }
  return md;
}

}  // namespace lidarq::eval
