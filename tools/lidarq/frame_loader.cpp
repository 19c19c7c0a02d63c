#include "frame_loader.hpp"

#include <algorithm>
#include <filesystem>
#include <variant>

#include <fmt/format.h>

#include "lidarq/labels.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq::cli {

namespace fs = std::filesystem;

namespace {

// The preset's geometry and cell, for every option still unset.
Status apply_sensor(const CLI::App& app, const SensorPreset& preset, FrameOptions& frame,
                    MetricOptions& metric) {
  GeometryOptions& g = frame.geometry;
  const ImageGeometry& p = preset.geometry;
  if (given(app, "--rows") && !p.row_elevation_deg.empty() && g.rows != p.rows)
    return fail(Errc::invalid_argument,
                fmt::format("--rows {} conflicts with --sensor {}: its {} beams each have a row",
                            g.rows, preset.name, p.rows));
  if (!given(app, "--rows")) g.rows = p.rows;
  g.cols = p.cols;  // sensor_preset already took an explicit --cols
  if (!given(app, "--fov-up")) g.fov_up = p.el_max_deg;
  if (!given(app, "--fov-down")) g.fov_down = p.el_min_deg;
  if (!given(app, "--az-min")) g.az_min = p.az_min_deg;
  if (!given(app, "--az-max")) g.az_max = p.az_max_deg;
  if (!given(app, "--cell")) metric.cell = fmt::format("{}x{}", preset.cell_rows, preset.cell_cols);
  return {};
}

// The rows and vertical field of view of a beam table, unless given: half the outer spacing
// past the outer beams, as the presets do, so the outer rows catch as much as inner ones.
Status apply_elevations(const CLI::App& app, const std::vector<double>& table,
                        const std::string& path, GeometryOptions& g) {
  const int n = static_cast<int>(table.size());
  if (n < 2) return fail(Errc::invalid_argument, path + ": an elevation table needs 2 or more beams");
  if (given(app, "--rows") && g.rows != n)
    return fail(Errc::invalid_argument,
                fmt::format("--rows {} conflicts with --elevations {}: it has {} beams", g.rows,
                            path, n));
  g.rows = n;
  if (!given(app, "--fov-up")) g.fov_up = table[0] + (table[0] - table[1]) / 2;
  if (!given(app, "--fov-down"))
    g.fov_down = table[n - 1] - (table[n - 2] - table[n - 1]) / 2;
  return {};
}

uint64_t pixels_with_returns(const RangeImage& image) {
  return static_cast<uint64_t>(
      std::count_if(image.range.begin(), image.range.end(), [](float r) { return r > 0; }));
}

}  // namespace

Result<FrameSettings> resolve_frame_options(CLI::App& app, const std::string& config_path,
                                            FrameOptions& frame, MetricOptions& metric) {
  if (!config_path.empty()) LIDARQ_TRY(apply_config_file(app, config_path));
  FrameSettings s;
  std::optional<SensorPreset> preset;
  if (!frame.sensor.empty() && !frame.elevations.empty())
    return fail(Errc::invalid_argument,
                "--sensor and --elevations both give the beam angles: choose one");
  if (!frame.sensor.empty()) {
    auto p = sensor_preset(frame.sensor, given(app, "--cols") ? frame.geometry.cols : 0);
    if (!p) return p.error().with_context("--sensor");
    preset = std::move(p).value();
    LIDARQ_TRY(apply_sensor(app, *preset, frame, metric));
    s.sensor = preset->name;
    s.intensity_max = preset->intensity_max;
  }
  std::vector<double> table;
  if (!frame.elevations.empty()) {
    auto t = read_elevation_table(frame.elevations);
    if (!t) return t.error();
    table = std::move(t).value();
    LIDARQ_TRY(apply_elevations(app, table, frame.elevations, frame.geometry));
  }
  auto geometry = to_geometry(frame.geometry);
  if (!geometry) return geometry.error();
  s.geometry = std::move(geometry).value();
  if (preset) s.geometry.row_elevation_deg = preset->geometry.row_elevation_deg;
  if (!table.empty()) s.geometry.row_elevation_deg = std::move(table);
  LIDARQ_TRY(validate(s.geometry));

  if (frame.rows_from == "ring") {
    if (preset && preset->rings.ring_to_row.empty())
      return fail(Errc::invalid_argument,
                  fmt::format("--rows-from ring: --sensor {} has no known ring convention; use "
                              "--rows-from elevation",
                              preset->name));
    s.rings = preset ? preset->rings : RingMapping::bottom_up(s.geometry.rows);
    if (auto ok = validate(*s.rings, s.geometry); !ok) return ok.error().with_context("--rows-from ring");
  } else if (frame.rows_from != "elevation") {
    return fail(Errc::invalid_argument,
                fmt::format("--rows-from '{}' is not elevation or ring", frame.rows_from));
  }

  auto fields = parse_bin_fields(frame.fields);
  if (!fields)
    return fail(Errc::invalid_argument, fmt::format("--fields '{}' is not xyzi or xyzir", frame.fields));
  s.read.bin_fields = *fields;
  s.read.pcd_bin_is_xyzir = !given(app, "--fields");
  s.read.image_geometry = s.geometry;
  s.labels = frame.labels;
  return s;
}

Result<ScoringSettings> resolve_frame_inputs(FrameInputOptions& o,
                                             const std::vector<std::string>& paths,
                                             GridCheck grid) {
  ScoringSettings s;
  auto frames = resolve_frame_options(*o.app, o.config, o.frame, o.metric);
  if (!frames) return frames.error();
  s.frames = std::move(frames).value();
  auto config = to_config(o.metric);
  if (!config) return config.error();
  s.config = *config;
  const bool grid_now = grid == GridCheck::up_front &&
                        !std::all_of(paths.begin(), paths.end(), is_range_image_file);
  LIDARQ_TRY(grid_now ? validate(s.config, s.frames.geometry)
                      : validate_alone(s.config, s.frames.geometry));
  return s;
}

Result<ScoringSettings> resolve_scoring_options(ScoringOptions& o,
                                                const std::vector<std::string>& paths,
                                                GridCheck grid) {
  return resolve_frame_inputs(o, paths, grid);
}

bool is_range_image_file(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".npy";
}

Status check_image_size(const LoadedFrame& frame, const MetricConfig& config,
                        const std::string& path) {
  if (auto ok = validate(config, frame.image.geometry); !ok) return ok.error().with_context(path);
  return {};
}

std::string label_path_for(const std::string& path) {
  const fs::path p(path);
  fs::path stem = p.filename();
  stem.replace_extension(".label");
  const fs::path beside = p.parent_path() / stem;
  const fs::path kitti = p.parent_path().parent_path() / "labels" / stem;
  std::error_code ec;
  if (!fs::exists(beside, ec) && fs::exists(kitti, ec)) return kitti.string();
  return beside.string();
}

std::map<uint32_t, uint64_t> label_counts(const PointCloud& cloud) {
  std::map<uint32_t, uint64_t> counts;
  for (uint32_t l : cloud.label) ++counts[l];
  return counts;
}

void add_label_counts(Json& record, const PointCloud& cloud) {
  if (!cloud.has_labels()) return;
  Json counts = Json::object();
  for (const auto& [cls, n] : label_counts(cloud)) counts[std::to_string(cls)] = n;
  record["labels"] = std::move(counts);
}

Result<LoadedFrame> load_frame(const std::string& path, const FrameSettings& settings) {
  auto frame = read_frame(path, settings.read);
  if (!frame) return frame.error();
  LoadedFrame out;
  if (auto* image = std::get_if<RangeImage>(&frame.value())) {
    if (settings.labels)
      return fail(Errc::invalid_argument,
                  path + ": --labels: a .npy range image has no points to label");
    out.image = std::move(*image);
    out.projected = false;
    out.stats.points_in = out.stats.points_used = out.stats.pixels_filled =
        pixels_with_returns(out.image);
    return out;
  }
  auto& cloud = std::get<PointCloud>(frame.value());
  if (settings.labels)
    if (auto ok = attach_labels(cloud, label_path_for(path)); !ok) return ok.error().with_context(path);
  auto projected = settings.rings ? project(cloud, settings.geometry, *settings.rings, &out.stats)
                                  : project(cloud, settings.geometry, &out.stats);
  if (!projected) return projected.error().with_context(path);
  out.image = std::move(projected).value();
  if (settings.labels || settings.keep_cloud) out.cloud = std::move(cloud);
  return out;
}

Result<LoadedFrame> load_scorable_frame(const std::string& path, const ScoringSettings& settings) {
  auto frame = load_frame(path, settings.frames);
  if (!frame) return frame;
  LIDARQ_TRY(check_image_size(*frame, settings.config, path));
  return frame;
}

}  // namespace lidarq::cli
