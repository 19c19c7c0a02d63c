#pragma once
// Option groups shared by the subcommands (geometry, metric, backend), their conversion into
// the library's configuration, and the exit codes every subcommand uses.

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "lidarq/geometry.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/result.hpp"
#include "lidarq/scorer.hpp"

namespace lidarq::cli {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailed = 1,      // a frame could not be scored, or no scorer could be made
  kExitUsage = 2,       // bad options, reported before anything is scored
  kExitValidation = 3,  // the Vulkan validation layers reported messages (LIDARQ_VALIDATION=1)
};

/// A subcommand's options and the code that runs it once the command line is parsed.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

/// --rows --cols --fov-up --fov-down --az-min --az-max; the defaults are the KITTI HDL-64E.
struct GeometryOptions {
  int rows = 64;
  int cols = 2048;
  double fov_up = 3.0;
  double fov_down = -25.0;
  double az_min = -180.0;
  double az_max = 180.0;
};
void add_geometry_options(CLI::App& app, GeometryOptions& options);
/// The geometry the options describe, checked by lidarq::validate.
Result<ImageGeometry> to_geometry(const GeometryOptions& options);

/// --cell --weights --gamma-ref --k --empty-cells.
struct MetricOptions {
  std::string cell = "8x64";
  std::string weights = "inverse-square";
  double gamma_ref = 0.0;
  CLI::Option* gamma_ref_option = nullptr;  // counts whether --gamma-ref was given
  double k = 1.0;
  std::string empty_cells = "skip";
};
void add_metric_options(CLI::App& app, MetricOptions& options);
/// The configuration the options describe; names parsed, values not yet validated.
Result<MetricConfig> to_config(const MetricOptions& options);
/// Checks a configuration on its own, before the image it will score is known: against a grid
/// of exactly one cell, which every cell size divides.
Status validate_alone(const MetricConfig& config, const ImageGeometry& angles);

/// --backend --device.
struct BackendOptions {
  std::string backend = "vulkan";
  std::string device;
};
void add_backend_options(CLI::App& app, BackendOptions& options);
/// Checks that --backend names a backend this build has.
Status check_backend(const BackendOptions& options);

/// Prints "lidarq: <message>" on stderr and returns kExitUsage.
int usage_error(const std::string& message);

/// Makes the scorer (with the validation layers when LIDARQ_VALIDATION=1), runs `body` with it,
/// destroys it and then returns kExitValidation if the layers said anything, else body's code.
/// A scorer that cannot be made is reported and gives kExitFailed.
int run_with_scorer(const BackendOptions& options, const std::function<int(Scorer&)>& body);

}  // namespace lidarq::cli
