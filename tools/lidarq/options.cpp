#include "options.hpp"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string_view>

#include <fmt/format.h>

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

}  // namespace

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
  app.add_option("--backend", o.backend,
                 fmt::format("Scorer backend: {}", fmt::join(scorer_backends(), ", ")))
      ->capture_default_str()->group(group);
  app.add_option("--device", o.device,
                 "Vulkan device by index or name substring (default: $LIDARQ_DEVICE, else the "
                 "best device)")
      ->group(group);
}

Status check_backend(const BackendOptions& o) {
  const auto names = scorer_backends();
  if (std::find(names.begin(), names.end(), o.backend) != names.end()) return {};
  return fail(Errc::invalid_argument,
              fmt::format("--backend '{}' is not one of: {}", o.backend, fmt::join(names, ", ")));
}

int usage_error(const std::string& message) {
  std::cerr << "lidarq: " << message << '\n';
  return kExitUsage;
}

int run_with_scorer(const BackendOptions& options, const std::function<int(Scorer&)>& body) {
  ScorerOptions so;
  so.device = options.device;
  if (validation_requested()) so.validation = std::make_shared<ValidationLog>();
  int code = kExitOk;
  {
    auto made = make_scorer(options.backend, so);
    if (!made) {
      std::cerr << "lidarq: " << made.error().message << '\n';
      return kExitFailed;
    }
    std::unique_ptr<Scorer> scorer = std::move(made).value();
    code = body(*scorer);
  }  // the scorer is gone: messages of device and instance teardown are in the log now
  if (so.validation && so.validation->count() > 0) {
    for (const auto& m : so.validation->messages()) std::cerr << "lidarq: validation: " << m << '\n';
    return kExitValidation;
  }
  return code;
}

}  // namespace lidarq::cli
