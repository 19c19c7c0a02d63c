// The frames of the study and how each is scored: synthetic scenes varied by seed, noise from
// simulate.hpp, real frames by their folder's format, and one scoring per cell size from which
// every intensity variant is recomputed exactly (K depends only on a cell's mean intensity).

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "lidarq/io.hpp"
#include "study.hpp"

namespace lidarq::eval {

std::string Variant::name() const {
  if (!intensity) return "I (multiplier off)";
  return fmt::format("{} k={:g}", mode == IntensityMode::paper ? "K*I (paper)" : "directional", k);
}

const SensorSetup& Study::sensor(const std::string& name) const {
  for (const auto& s : sensors)
    if (s.preset.name == name) return s;
  return sensors.front();
}

Variant Study::chosen_for(const std::string& name) const {
  Variant v = chosen;
  auto it = chosen_cell.find(name);
  v.cell = it == chosen_cell.end() ? 0 : it->second;
  return v;
}

std::vector<double> Study::severities() const {
  if (quick) return {0.25, 0.5, 1.0};
  return {0.1, 0.25, 0.5, 0.75, 1.0};
}

std::vector<uint64_t> Study::seeds() const {
  if (quick) return {1, 2};
  return {1, 2, 3, 4};
}

SceneParams scene_params(uint64_t seed) {
  SceneParams p;
  // A quiet street, a busy one, a narrow one with trees, a wide open one: cycled by seed.
  switch (seed % 4) {
    case 1: break;
    case 2: p.vehicles = 20; p.trees = 3; break;
    case 3: p.vehicles = 6; p.trees = 12; p.setback_m = 9.0; break;
    case 0: p.vehicles = 3; p.trees = 2; p.setback_m = 18.0; p.pole_spacing_m = 40.0; break;
  }
  return p;
}

Result<PointCloud> synthetic_frame(const SensorPreset& preset, const Scene& scene, uint64_t seed) {
  SensorModel sensor;
  sensor.intensity_max = preset.intensity_max;
  return render_scene(scene, preset.geometry, sensor, seed);
}

Result<PointCloud> add_noise(const PointCloud& cloud, const SensorPreset& preset,
                             const NoiseSpec& spec, uint64_t seed) {
  NoiseContext context;
  context.geometry = preset.geometry;
  context.intensity_max = preset.intensity_max;
  context.seed = seed;
  return apply_noise(cloud, spec, context);
}

Result<SensorSetup> sensor_setup(const std::string& name) {
  SensorSetup s;
  auto preset = sensor_preset(name);
  if (!preset) return preset.error();
  s.preset = *preset;
  s.cells = {{preset->cell_rows, preset->cell_cols}};
  SetupRequest request;
  request.flags.sensor = name;
  auto by_elevation = make_frame_setup(request);
  if (!by_elevation) return by_elevation.error();
  s.by_elevation = std::move(by_elevation).value();
  if (!preset->rings.ring_to_row.empty()) {
    request.flags.rows_from = RowsFrom::ring;
    auto by_ring = make_frame_setup(request);
    if (!by_ring) return by_ring.error();
    s.by_ring = std::move(by_ring).value();
  }
  return s;
}

Result<RangeImage> project_for(const PointCloud& cloud, const SensorSetup& sensor) {
  const FrameSetup& setup =
      cloud.has_ring() && sensor.by_ring ? *sensor.by_ring : sensor.by_elevation;
  auto frame = frame_image(cloud, setup);
  if (!frame) return frame.error();
  return std::move(frame->image);
}

Result<PointCloud> read_real(const std::filesystem::path& path) {
  auto frame = read_frame(path.string());
  if (!frame) return frame.error();
  if (auto* cloud = std::get_if<PointCloud>(&frame.value())) return std::move(*cloud);
  return fail(Errc::invalid_argument, path.string() + ": not a point cloud");
}

std::vector<std::filesystem::path> files_in(const std::filesystem::path& dir,
                                            const std::string& suffix) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().string().ends_with(suffix)) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

double median_intensity(const std::vector<const PointCloud*>& clouds) {
  std::vector<double> all;
  for (const PointCloud* c : clouds) all.insert(all.end(), c->intensity.begin(), c->intensity.end());
  return median(std::move(all));
}

Result<Eval> evaluate(Study& study, const SensorSetup& sensor, const PointCloud& cloud,
                      double gamma_ref, bool with_baselines) {
  auto image = project_for(cloud, sensor);
  if (!image) return image.error();
  Eval e;
  e.sensor = sensor.preset.name;
  e.gamma_ref = gamma_ref;
  for (const auto& [a, b] : sensor.cells) {
    MetricConfig c;
    c.cell_rows = a;
    c.cell_cols = b;
    c.gamma_ref = gamma_ref;
    c.k = 1.0;
    auto scored = study.scorer->score(*image, c);
    if (!scored) return scored.error();
    e.by_cell.push_back(std::move(scored).value());
  }
  if (with_baselines) {
    MetricConfig c;
    c.cell_rows = sensor.cells[0].first;
    c.cell_cols = sensor.cells[0].second;
    auto b = image_baselines(*image, c);
    if (!b) return b.error();
    e.baselines = *b;
    DrorParams dror;
    dror.angular_resolution_deg = sensor.preset.geometry.delta_az();
    auto d = dynamic_radius_outlier_removal(cloud, dror);
    if (!d) return d.error();
    e.baselines.dror_removed = d->fraction;
  }
  return e;
}

double Eval::score(const Variant& v) const {
  const FrameScore& base = by_cell.at(static_cast<std::size_t>(v.cell));
  FrameScore f = base;
  MetricConfig c;
  c.gamma_ref = gamma_ref;
  c.k = v.k;
  c.intensity = v.mode;
  if (!v.intensity) c.gamma_ref.reset();
  for (std::size_t i = 0; i < f.n.size(); ++i)
    if (f.n[i] > 0) f.multiplier[i] = intensity_multiplier(f.mean_intensity[i], c);
  finish_frame(f, c);
  return f.score ? *f.score : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace lidarq::eval

namespace lidarq::eval {

std::vector<std::string> false_positive_scenes() {
  return {"close vehicle", "power lines", "vegetation"};
}

Scene false_positive_scene(const std::string& name, uint64_t seed) {
  SceneParams params = scene_params(seed);
  if (name == "vegetation") {
    // A tree-lined street: crowns on both pavements every few metres, as in a park road.
    params.trees = 40;
    params.leaves_per_tree = 400;
  }
  Scene scene = make_scene(params, seed);
  if (name == "close vehicle") {
    // A truck alongside in the next lane on the left and a car close on the right: a large
    // part of the view is one near surface seen at grazing angles.
    scene.boxes.push_back(SceneBox{-5.0, 7.0, 1.9, 4.4, 0.0, 3.6, 0.5});
    scene.boxes.push_back(SceneBox{-2.0, 2.6, -3.7, -1.9, 0.0, 1.5, 0.7});
  } else if (name == "power lines") {
    // Cables 4 cm thick (a ray is a line; real beams are a few cm wide at these ranges) along
    // both sides of the road and across it: thin, sparse, isolated returns against the sky.
    for (double y : {-8.5, 8.5})
      for (double z : {8.0, 8.6, 9.2})
        scene.boxes.push_back(SceneBox{-130.0, 130.0, y - 0.02, y + 0.02, z - 0.02, z + 0.02, 0.3});
    for (double x : {12.0, 35.0, -20.0})
      for (double z : {7.5, 8.1})
        scene.boxes.push_back(SceneBox{x - 0.02, x + 0.02, -40.0, 40.0, z - 0.02, z + 0.02, 0.3});
  }
  return scene;
}

}  // namespace lidarq::eval
