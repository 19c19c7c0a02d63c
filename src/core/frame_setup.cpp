// make_frame_setup: the one place where a request's flags, its config file, the sensor preset
// and the built-in default (the hdl64 preset) become the setup a run scores under.

#include "lidarq/frame_setup.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "lidarq/calibration.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/quote_bytes.hpp"

#ifndef LIDARQ_VERSION
#error "LIDARQ_VERSION must be defined by the build (the CMake project version)"
#endif

namespace lidarq {

namespace {

// The config file's setup values; its other keys must be the caller's.
Result<SetupOptions> config_options(const SetupRequest& request) {
  SetupOptions o;
  if (request.config_file.empty()) return o;
  auto file = read_config_file(request.config_file);
  if (!file) return file.error();
  const auto& caller = request.caller_keys;
  for (const auto& [key, values] : file->entries) {
    if (is_calibration_key(key)) continue;  // read_calibration's
    if (!is_setup_option(key)) {
      if (key != "config" && std::find(caller.begin(), caller.end(), key) != caller.end()) continue;
      return fail(Errc::invalid_argument,
                  fmt::format("{}: unknown key '{}' (keys are the long options without dashes: "
                              "{})",
                              request.config_file, key, fmt::join(setup_option_names(), ", ")));
    }
    if (values.size() != 1)
      return fail(Errc::invalid_argument,
                  fmt::format("{}: {}: one value, not a list", request.config_file, key));
    if (auto ok = set_option(o, key, values[0]); !ok)
      return ok.error().with_context(request.config_file);
  }
  return o;
}

// The vertical field of view of a beam table: half the outer spacing past the outer beams, as
// the presets do, so the outer rows catch as much as the inner ones.
void fov_of_table(const std::vector<double>& t, ImageGeometry& g) {
  const std::size_t n = t.size();
  g.el_max_deg = t[0] + (t[0] - t[1]) / 2;
  g.el_min_deg = t[n - 1] - (t[n - 2] - t[n - 1]) / 2;
}

Status check_table(const std::vector<double>& t, const std::string& what) {
  if (t.size() < 2)
    return fail(Errc::invalid_argument, what + ": an elevation table needs 2 or more beams");
  for (std::size_t i = 1; i < t.size(); ++i)
    if (!(t[i] < t[i - 1]))
      return fail(Errc::invalid_argument,
                  what + ": beam elevations must be distinct, listed highest first");
  return {};
}

Result<FrameSetup> resolve(const SetupOptions& o) {
  const bool table = o.elevations || o.elevation_table;
  if (o.sensor && table)
    return fail(Errc::invalid_argument,
                "sensor and elevations both give the beam angles: choose one");
  FrameSetup s;
  const std::string name = o.sensor.value_or(kDefaultSensor);
  auto preset = sensor_preset(name, o.cols.value_or(0));
  if (!preset) return preset.error().with_context("sensor");
  ImageGeometry g = preset->geometry;
  s.sensor = preset->name;
  s.intensity_max = preset->intensity_max;
  s.beams = g.row_elevation_deg.empty() ? "uniform" : "preset";
  // Without a sensor, rows or a vertical field of view describe the user's own grid.
  const bool custom = table || (!o.sensor && (o.rows || o.fov_up || o.fov_down));
  if (o.sensor && o.rows && !g.row_elevation_deg.empty() && *o.rows != g.rows)
    return fail(Errc::invalid_argument,
                fmt::format("rows {} conflicts with sensor {}: its {} beams each have a row",
                            *o.rows, preset->name, g.rows));
  if (custom) {
    s.sensor = kCustomSensor;
    s.intensity_max = 0;
    s.beams = "uniform";
    g.row_elevation_deg.clear();
  }
  if (table) {
    std::vector<double> t;
    std::string what = "elevations";
    if (o.elevation_table) {
      t = *o.elevation_table;
    } else {
      auto read = read_elevation_table(*o.elevations);
      if (!read) return read.error();
      t = std::move(read).value();
      what = *o.elevations;
      s.elevations_file = *o.elevations;
    }
    LIDARQ_TRY(check_table(t, what));
    const int n = static_cast<int>(t.size());
    if (o.rows && *o.rows != n)
      return fail(Errc::invalid_argument,
                  fmt::format("rows {} conflicts with elevations {}: it has {} beams", *o.rows,
                              what, n));
    g.rows = n;
    fov_of_table(t, g);
    g.row_elevation_deg = std::move(t);
    s.beams = "table";
  }
  if (o.rows) g.rows = *o.rows;
  if (o.fov_up) g.el_max_deg = *o.fov_up;
  if (o.fov_down) g.el_min_deg = *o.fov_down;
  if (o.az_min) g.az_min_deg = *o.az_min;
  if (o.az_max) g.az_max_deg = *o.az_max;
  LIDARQ_TRY(validate(g));
  s.geometry = g;

  s.rows_from = o.rows_from.value_or(RowsFrom::elevation);
  if (s.rows_from == RowsFrom::ring) {
    if (!custom && preset->rings.ring_to_row.empty())
      return fail(Errc::invalid_argument,
                  fmt::format("rows-from ring: sensor {} has no known ring convention; use "
                              "rows-from elevation",
                              preset->name));
    // A custom sensor: Velodyne's convention, row = rows-1-ring.
    s.rings = custom ? RingMapping::bottom_up(g.rows) : preset->rings;
    if (auto ok = validate(*s.rings, g); !ok) return ok.error().with_context("rows-from ring");
  }

  s.fields = o.fields;
  s.read.bin_fields = o.fields.value_or(BinFields::xyzi);
  s.read.pcd_bin_is_xyzir = !o.fields;
  s.read.image_geometry = g;
  s.labels = o.labels.value_or(false);
  s.intensity_field = o.intensity_field.value_or("");
  s.read.intensity_field = s.intensity_field;
  s.extrinsic = o.extrinsic;

  MetricConfig& m = s.metric;
  const CellSize cell = o.cell.value_or(CellSize{preset->cell_rows, preset->cell_cols});
  m.cell_rows = cell.rows;
  m.cell_cols = cell.cols;
  if (o.weights) m.weights = *o.weights;
  m.gamma_ref = o.gamma_ref;
  if (o.k) m.k = *o.k;
  if (o.empty_cells) m.empty_cells = *o.empty_cells;
  if (o.intensity) m.intensity = *o.intensity;
  // The configuration on its own: against a grid of exactly one cell, which every cell size
  // divides (a .npy image brings its own size; check_grid is the check against the image).
  if (m.cell_rows <= 0 || m.cell_cols <= 0)
    return fail(Errc::invalid_argument,
                fmt::format("cell size {}x{} must be positive", m.cell_rows, m.cell_cols));
  ImageGeometry one_cell = g;
  one_cell.rows = m.cell_rows;
  one_cell.cols = m.cell_cols;
  one_cell.row_elevation_deg.clear();
  LIDARQ_TRY(validate(m, one_cell));
  return s;
}

}  // namespace

Result<SetupOptions> requested_options(const SetupRequest& request) {
  auto config = config_options(request);
  if (!config) return config.error();
  // A config's gamma-ref is a mean of its intensity field: under another field (signal against
  // reflectivity: thousands against 0-255) it would judge every frame dim or bright.
  const SetupOptions& f = request.flags;
  if (config->gamma_ref && config->intensity_field && !f.gamma_ref && f.intensity_field &&
      *f.intensity_field != *config->intensity_field)
    return fail(Errc::invalid_argument,
                fmt::format("--intensity-field {}: the gamma-ref {} of {} is a mean of {}, and each "
                            "field has its own: calibrate again with --intensity-field {}, or "
                            "give --gamma-ref",
                            quote_bytes(*f.intensity_field), *config->gamma_ref,
                            quote_bytes(request.config_file), quote_bytes(*config->intensity_field),
                            quote_bytes(*f.intensity_field)));
  return merge(request.flags, *config);
}

Result<FrameSetup> make_frame_setup(const SetupRequest& request) {
  auto options = requested_options(request);
  if (!options) return options.error();
  return resolve(*options);
}

const FrameSetup& default_frame_setup() {
  static const FrameSetup setup = [] {
    auto s = make_frame_setup({});
    return s ? std::move(s).value() : FrameSetup{};
  }();
  return setup;
}

Status check_grid(const FrameSetup& setup) { return validate(setup.metric, setup.geometry); }

const char* lidarq_version() { return LIDARQ_VERSION; }

}  // namespace lidarq
