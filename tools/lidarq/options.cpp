#include "options.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <vector>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <string_view>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "lidarq/quote_bytes.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/validation_log.hpp"

namespace lidarq::cli {

namespace {

// "AxB" with A, B positive integers.
std::optional<std::pair<int, int>> parse_cell(std::string_view s) {
  auto x = s.find_first_of("xX");
  if (x == std::string_view::npos) return std::nullopt;
  auto number = [](std::string_view t) -> std::optional<int> {
    int v = 0;
    auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc{} || end != t.data() + t.size()) return std::nullopt;
    return v;
  };
  auto a = number(s.substr(0, x));
  auto b = number(s.substr(x + 1));
  if (!a || !b) return std::nullopt;
  return std::pair{*a, *b};
}

bool validation_requested() {
  const char* env = std::getenv("LIDARQ_VALIDATION");
  return env && *env && std::string_view(env) != "0";
}

// A config file's entries as the command line would give them: key -> values.
using ConfigEntries = std::vector<std::pair<std::string, std::vector<std::string>>>;

std::string lowercase_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// One TOML value as option text; nullopt for tables and other values no option takes.
std::optional<std::string> toml_scalar(const toml::node& node) {
  if (auto v = node.as_string()) return v->get();
  if (auto v = node.as_integer()) return std::to_string(v->get());
  if (auto v = node.as_floating_point()) return fmt::format("{}", v->get());
  if (auto v = node.as_boolean()) return v->get() ? "true" : "false";
  return std::nullopt;
}

Result<ConfigEntries> read_toml_config(const std::string& path) {
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    return fail(Errc::parse, fmt::format("{}: line {}: {}", quote_bytes(path),
                                         e.source().begin.line, quote_bytes(e.description())));
  }
  ConfigEntries out;
  for (const auto& [key, node] : table) {
    std::vector<std::string> values;
    if (auto array = node.as_array()) {
      for (const auto& item : *array) {
        auto v = toml_scalar(item);
        if (!v)
          return fail(Errc::parse, fmt::format("{}: {}: not a list of values", quote_bytes(path),
                                               quote_bytes(key.str(), kQuotedBytes)));
        values.push_back(*v);
      }
    } else {
      auto v = toml_scalar(node);
      if (!v)
        return fail(Errc::parse,
                    fmt::format("{}: {}: a table is not an option value", quote_bytes(path),
                                quote_bytes(key.str(), kQuotedBytes)));
      values.push_back(*v);
    }
    out.emplace_back(std::string(key.str()), std::move(values));
  }
  return out;
}

// One JSON value as option text; nullopt for objects and null.
std::optional<std::string> json_scalar(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return v.dump();
  return std::nullopt;
}

Result<ConfigEntries> read_json_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io, quote_bytes(path) + ": cannot open");
  auto doc = nlohmann::json::parse(in, nullptr, false);
  if (doc.is_discarded()) return fail(Errc::parse, quote_bytes(path) + ": not valid JSON");
  if (!doc.is_object())
    return fail(Errc::parse, quote_bytes(path) + ": not a JSON object of option values");
  ConfigEntries out;
  for (const auto& [key, value] : doc.items()) {
    std::vector<std::string> values;
    if (value.is_array()) {
      for (const auto& item : value) {
        auto v = json_scalar(item);
        if (!v)
          return fail(Errc::parse, fmt::format("{}: {}: not a list of values", quote_bytes(path),
                                               quote_bytes(key, kQuotedBytes)));
        values.push_back(*v);
      }
    } else {
      auto v = json_scalar(value);
      if (!v)
        return fail(Errc::parse, fmt::format("{}: {}: not an option value", quote_bytes(path),
                                             quote_bytes(key, kQuotedBytes)));
      values.push_back(*v);
    }
    out.emplace_back(key, std::move(values));
  }
  return out;
}

}  // namespace

void add_frame_options(CLI::App& app, FrameOptions& o) {
  add_geometry_options(app, o.geometry);
  const char* group = "Frames";
  app.add_option("--sensor", o.sensor,
                 fmt::format("Sensor preset (rows, columns, beam angles, default cell): {}. "
                             "Geometry and --cell options given explicitly override it",
                             fmt::join(sensor_names(), ", ")))
      ->group(group);
  app.add_option("--elevations", o.elevations,
                 "File of beam elevations in degrees, one per line: rows follow the beams "
                 "(sets --rows and the vertical field of view)")
      ->group(group);
  app.add_option("--rows-from", o.rows_from,
                 "elevation: a point's row from its elevation; ring: from its ring field "
                 "(through the --sensor's convention, else Velodyne's row = rows-1-ring)")
      ->capture_default_str()->group(group);
  app.add_flag("--labels", o.labels,
               "Attach the SemanticKITTI .label file of each .bin (NAME.label beside it, or "
               "../labels/NAME.label)")
      ->group(group);
  app.add_option("--fields", o.fields,
                 "Record layout of .bin files: xyzi or xyzir (default: xyzir for names ending "
                 ".pcd.bin, else xyzi)")
      ->group(group);
}

CLI::Option* add_config_option(CLI::App& app, std::string& path) {
  return app.add_option("--config", path,
                        "Options from a TOML (.toml) or JSON (.json) file, keys the long "
                        "options without dashes; the command line overrides it")
      ->group("Config");
}

bool given(const CLI::App& app, const std::string& name) {
  const CLI::Option* opt = app.get_option_no_throw(name);
  return opt && opt->count() > 0;
}

Status apply_config_file(CLI::App& app, const std::string& path) {
  const std::string ext = lowercase_extension(path);
  Result<ConfigEntries> entries =
      ext == ".json" ? read_json_config(path)
      : ext == ".toml"
          ? read_toml_config(path)
          : Result<ConfigEntries>(fail(Errc::invalid_argument,
                                       quote_bytes(path) +
                                           ": a config file must end .toml or .json"));
  if (!entries) return entries.error();
  for (const auto& [key, values] : *entries) {
    CLI::Option* opt = key == "config" || key == "help" ? nullptr
                                                        : app.get_option_no_throw("--" + key);
    if (!opt)
      return fail(Errc::invalid_argument,
                  fmt::format("{}: unknown key '{}' (keys are the long options of lidarq {} "
                              "without dashes)", quote_bytes(path),
                              quote_bytes(key, kQuotedBytes), app.get_name()));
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

void add_geometry_options(CLI::App& app, GeometryOptions& o) {
  const char* group = "Image geometry (defaults: KITTI HDL-64E)";
  app.add_option("--rows", o.rows, "Image rows M")->capture_default_str()->group(group);
  app.add_option("--cols", o.cols, "Image columns N")->capture_default_str()->group(group);
  app.add_option("--fov-up", o.fov_up, "Top of the vertical field of view, degrees")
      ->capture_default_str()->group(group);
  app.add_option("--fov-down", o.fov_down, "Bottom of the vertical field of view, degrees")
      ->capture_default_str()->group(group);
  app.add_option("--az-min", o.az_min, "Smallest azimuth, degrees")
      ->capture_default_str()->group(group);
  app.add_option("--az-max", o.az_max, "Largest azimuth, degrees")
      ->capture_default_str()->group(group);
}

Result<ImageGeometry> to_geometry(const GeometryOptions& o) {
  ImageGeometry g;
  g.rows = o.rows;
  g.cols = o.cols;
  g.el_max_deg = o.fov_up;
  g.el_min_deg = o.fov_down;
  g.az_min_deg = o.az_min;
  g.az_max_deg = o.az_max;
  LIDARQ_TRY(validate(g));
  return g;
}

void add_metric_options(CLI::App& app, MetricOptions& o) {
  const char* group = "Metric";
  app.add_option("--cell", o.cell, "Cell size AxB: A rows by B columns of pixels")
      ->capture_default_str()->group(group);
  app.add_option("--weights", o.weights, "Pair weights: inverse-square or uniform")
      ->capture_default_str()->group(group);
  o.gamma_ref_option =
      app.add_option("--gamma-ref", o.gamma_ref,
                     "Reference intensity (> 0) of the intensity multiplier; without it the "
                     "multiplier is off and the output says so")
          ->group(group);
  app.add_option("--k", o.k, "Scale of the intensity multiplier (>= 0)")
      ->capture_default_str()->group(group);
  app.add_option("--empty-cells", o.empty_cells,
                 "skip: mean over occupied cells; zero: empty cells count 0")
      ->capture_default_str()->group(group);
  app.add_option("--intensity", o.intensity,
                 "directional: K*I for I < 0, I/K for I >= 0 (a dim cell always looks more "
                 "anomalous); paper: K*I as the paper writes it")
      ->capture_default_str()->group(group);
}

Result<MetricConfig> to_config(const MetricOptions& o) {
  MetricConfig c;
  auto cell = parse_cell(o.cell);
  if (!cell)
    return fail(Errc::invalid_argument,
                fmt::format("--cell '{}' is not AxB (rows x columns, e.g. 8x64)", o.cell));
  c.cell_rows = cell->first;
  c.cell_cols = cell->second;
  auto weights = parse_weights(o.weights);
  if (!weights)
    return fail(Errc::invalid_argument,
                fmt::format("--weights '{}' is not inverse-square or uniform", o.weights));
  c.weights = *weights;
  auto empty = parse_empty_cells(o.empty_cells);
  if (!empty)
    return fail(Errc::invalid_argument,
                fmt::format("--empty-cells '{}' is not skip or zero", o.empty_cells));
  c.empty_cells = *empty;
  auto intensity = parse_intensity_mode(o.intensity);
  if (!intensity)
    return fail(Errc::invalid_argument,
                fmt::format("--intensity '{}' is not directional or paper", o.intensity));
  c.intensity = *intensity;
  if (o.gamma_ref_option && o.gamma_ref_option->count() > 0) c.gamma_ref = o.gamma_ref;
  c.k = o.k;
  return c;
}

Status validate_alone(const MetricConfig& config, const ImageGeometry& angles) {
  ImageGeometry one_cell = angles;
  one_cell.rows = config.cell_rows;
  one_cell.cols = config.cell_cols;
  one_cell.row_elevation_deg.clear();
  return validate(config, one_cell);
}

void add_backend_options(CLI::App& app, BackendOptions& o) {
  const char* group = "Backend";
  app.add_option_function<std::string>(
         "--backend", [&o](const std::string& name) { o.backend = parse_backend(name).value(); },
         fmt::format("Scorer backend: {} (default: {}: a hardware Vulkan GPU when there is one, "
                     "else cpu; `lidarq devices` says which and why)",
                     fmt::join(backend_names(), ", "), to_string(o.backend)))
      ->check(CLI::IsMember(backend_names()))
      ->group(group);
  app.add_option("--device", o.device,
                 "Vulkan device by index or name substring (default: $LIDARQ_DEVICE, else the "
                 "best device)")
      ->group(group);
}

void add_frame_input_options(CLI::App& app, FrameInputOptions& o) {
  o.app = &app;
  add_config_option(app, o.config);
  add_frame_options(app, o.frame);
  add_metric_options(app, o.metric);
}

void add_scoring_options(CLI::App& app, ScoringOptions& o) {
  add_frame_input_options(app, o);
  add_backend_options(app, o.backend);
}

namespace {

int print_error(const std::string& message, ExitCode code) {
  std::cerr << "lidarq: " << quote_bytes(message) << '\n';  // a path in it may be any bytes
  return code;
}

}  // namespace

int usage_error(const std::string& message) { return print_error(message, kExitUsage); }

int failed(const std::string& message) { return print_error(message, kExitFailed); }

ScorerOptions scorer_options(const BackendOptions& options) {
  ScorerOptions so;
  so.device = options.device;
  if (validation_requested()) so.validation = std::make_shared<ValidationLog>();
  return so;
}

int report_validation(const ScorerOptions& so, int code) {
  if (so.validation && so.validation->count() > 0) {
    for (const auto& m : so.validation->messages()) std::cerr << "lidarq: validation: " << m << '\n';
    return kExitValidation;
  }
  return code;
}

void print_fallback_warning(FallbackScorer& scorer) {
  if (auto w = scorer.take_warning()) std::cerr << "lidarq: warning: " << *w << '\n';
}

Result<std::unique_ptr<FallbackScorer>> make_cli_scorer(const BackendOptions& options,
                                                        const ScorerOptions& so) {
  FallbackOptions fo;
  fo.fallback = options.fallback;
  fo.scorer = so;
  auto made = FallbackScorer::create(options.backend, std::move(fo));
  if (made) print_fallback_warning(**made);
  return made;
}

int run_with_scorer(const BackendOptions& options,
                    const std::function<int(FallbackScorer&)>& body) {
  const ScorerOptions so = scorer_options(options);
  int code = kExitOk;
  {
    auto made = make_cli_scorer(options, so);
    if (!made) {
      std::cerr << "lidarq: " << made.error().message << '\n';
      return kExitFailed;
    }
    code = body(**made);
    print_fallback_warning(**made);
  }  // the scorer is gone: messages of device and instance teardown are in the log now
  return report_validation(so, code);
}

}  // namespace lidarq::cli
