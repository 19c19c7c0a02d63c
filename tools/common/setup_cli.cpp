#include "setup_cli.hpp"

#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lidarq/calibration.hpp"
#include "lidarq/quote_bytes.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq::cli {

namespace {

struct OptionHelp {
  const char* name;
  const char* group;
  std::string text;
};

// What --help shows as the value of each option.
const char* type_name(const std::string& name) {
  static const std::map<std::string, const char*> types = {
      {"sensor", "NAME"},       {"elevations", "FILE"},     {"rows", "INT"},
      {"cols", "INT"},          {"fov-up", "DEG"},          {"fov-down", "DEG"},
      {"az-min", "DEG"},        {"az-max", "DEG"},          {"rows-from", "elevation|ring"},
      {"fields", "xyzi|xyzir"}, {"cell", "AxB"},            {"weights", "NAME"},
      {"gamma-ref", "FLOAT"},   {"k", "FLOAT"},             {"empty-cells", "skip|zero"},
      {"intensity", "directional|paper"}, {"intensity-field", "NAME"},
      {"extrinsic", "\"X Y Z ROLL PITCH YAW\"|4x4"}};
  auto it = types.find(name);
  return it == types.end() ? "TEXT" : it->second;
}

std::vector<OptionHelp> option_help() {
  const FrameSetup& d = default_frame_setup();
  const ImageGeometry& g = d.geometry;
  const char* frames = "Frames";
  const char* geometry = "Image geometry (default: the sensor preset's, hdl64 without --sensor)";
  const char* metric = "Metric";
  return {
      {"sensor", frames,
       fmt::format("Sensor preset (rows, columns, beam angles, cell): {}. Default {}: "
                   "`lidarq score FILE` is `lidarq score --sensor {} FILE`",
                   fmt::join(sensor_names(), ", "), kDefaultSensor, kDefaultSensor)},
      {"elevations", frames,
       "File of beam elevations in degrees, one per line: rows follow the beams (sets --rows "
       "and the vertical field of view; the sensor is then 'custom')"},
      {"rows", geometry,
       fmt::format("Image rows M ({}: {}). Without --sensor, --rows, --fov-up or --fov-down "
                   "give uniform rows (sensor 'custom')",
                   kDefaultSensor, g.rows)},
      {"cols", geometry, fmt::format("Image columns N ({}: {})", kDefaultSensor, g.cols)},
      {"fov-up", geometry,
       fmt::format("Top of the vertical field of view, degrees ({}: {})", kDefaultSensor,
                   g.el_max_deg)},
      {"fov-down", geometry,
       fmt::format("Bottom of the vertical field of view, degrees ({}: {})", kDefaultSensor,
                   g.el_min_deg)},
      {"az-min", geometry, fmt::format("Smallest azimuth, degrees ({})", g.az_min_deg)},
      {"az-max", geometry, fmt::format("Largest azimuth, degrees ({})", g.az_max_deg)},
      {"rows-from", frames,
       "elevation (default): a point's row from its elevation; ring: from its ring field "
       "(through the sensor's convention; Velodyne's row = rows-1-ring for a custom one)"},
      {"labels", frames,
       "Attach the SemanticKITTI .label file of each .bin (NAME.label beside it, or "
       "../labels/NAME.label)"},
      {"fields", frames,
       "Record layout of .bin files: xyzi or xyzir (default: xyzir for names ending .pcd.bin, "
       "else xyzi)"},
      {"cell", metric,
       fmt::format("Cell size AxB: A rows by B columns of pixels (default: the sensor "
                   "preset's; {}: {}x{})",
                   kDefaultSensor, d.metric.cell_rows, d.metric.cell_cols)},
      {"weights", metric,
       fmt::format("Pair weights: inverse-square or uniform ({})", to_string(d.metric.weights))},
      {"gamma-ref", metric,
       "Reference intensity (> 0) of the intensity multiplier; without it the multiplier is "
       "off and the output says so"},
      {"k", metric, fmt::format("Scale of the intensity multiplier (>= 0; {})", d.metric.k)},
      {"empty-cells", metric,
       fmt::format("skip: mean over occupied cells; zero: empty cells count 0 ({})",
                   to_string(d.metric.empty_cells))},
      {"intensity", metric,
       fmt::format("directional: K*I for I < 0, I/K for I >= 0 (a dim cell always looks more "
                   "anomalous); paper: K*I as the paper writes it ({})",
                   to_string(d.metric.intensity))},
      {"intensity-field", frames,
       "The field read as intensity (PCD, PLY; ROS recordings: the PointCloud2 field of that "
       "exact name; Ouster captures: signal or reflectivity). Default: the first of "
       "intensity, reflectance, reflectivity, remission, scalar_Intensity, signal, i the file "
       "has (a PointCloud2: intensity, reflectivity, i)"},
      {"extrinsic", frames,
       "The sensor's pose in the data's frame, \"x y z roll pitch yaw\" (m, deg) or 16 numbers "
       "of a row-major 4x4: points are moved into the sensor's frame before projection"},
  };
}

}  // namespace

void add_setup_options(CLI::App& app, SetupCli& o) {
  o.app = &app;
  app.add_option("--config", o.config,
                 "Options from a TOML (.toml) or JSON (.json) file, keys the long options "
                 "without dashes; the command line overrides it")
      ->group("Config");
  for (const auto& h : option_help()) {
    const std::string flag = std::string("--") + h.name;
    if (std::string(h.name) == "labels")
      app.add_flag(flag, o.labels, h.text)->group(h.group);
    else
      app.add_option(flag, o.values[h.name], h.text)->type_name(type_name(h.name))->group(h.group);
  }
}

bool given(const CLI::App& app, const std::string& name) {
  const CLI::Option* opt = app.get_option_no_throw(name);
  return opt && opt->count() > 0;
}

Result<SetupRequest> setup_request(const SetupCli& o) {
  SetupRequest r;
  r.config_file = o.config;
  for (const auto& name : setup_option_names()) {
    if (!given(*o.app, "--" + name)) continue;
    const std::string text = name == "labels" ? (o.labels ? "true" : "false") : o.values.at(name);
    if (auto ok = set_option(r.flags, name, text); !ok)
      return fail(Errc::invalid_argument, "--" + ok.error().message);
  }
  for (const CLI::Option* opt : o.app->get_options()) {
    const std::string name = opt->get_single_name();
    if (!opt->get_lnames().empty() && !is_setup_option(name) && name != "help" && name != "config")
      r.caller_keys.push_back(name);
  }
  return r;
}

Status apply_config_file(CLI::App& app, const std::string& path) {
  auto file = read_config_file(path);
  if (!file) return file.error();
  for (const auto& [key, values] : file->entries) {
    if (is_setup_option(key) || is_calibration_key(key) || key == "config" || key == "help") continue;
    CLI::Option* opt = app.get_option_no_throw("--" + key);
    if (!opt)
      return fail(Errc::invalid_argument,
                  fmt::format("{}: unknown key '{}' (keys are the long options of {} without "
                              "dashes)",
                              quote_bytes(path), quote_bytes(key, kQuotedBytes),
                              std::filesystem::path(app.get_name()).filename().string()));
    if (opt->count() > 0) continue;  // the command line wins
    try {
      for (const auto& v : values) opt->add_result(v);
      opt->run_callback();
    } catch (const CLI::Error& e) {
      return fail(Errc::invalid_argument, fmt::format("{}: {}: {}", quote_bytes(path),
                                                      quote_bytes(key, kQuotedBytes),
                                                      quote_bytes(e.what())));
    }
  }
  return {};
}

}  // namespace lidarq::cli
