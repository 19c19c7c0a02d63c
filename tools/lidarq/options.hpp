#pragma once
// Option groups shared by the subcommands (geometry, frames, metric, backend, --config), their
// conversion into the library's configuration, and the exit codes every subcommand uses.
//
// Where a value comes from, first match wins: the command line, then --config FILE, then the
// --sensor preset, then the built-in default below.

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "lidarq/geometry.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/result.hpp"
#include "lidarq/fallback_scorer.hpp"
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

/// How frames are read and projected: --sensor --elevations --rows-from --labels --fields, plus
/// the geometry options. Resolved into a FrameSettings by frame_loader.hpp.
struct FrameOptions {
  GeometryOptions geometry;
  std::string sensor;      // empty: no preset
  std::string elevations;  // a file of beam elevations (one per line), for sensors not listed
  std::string rows_from = "elevation";  // or "ring"
  bool labels = false;     // attach SemanticKITTI .label files
  std::string fields = "xyzi";
};
/// Adds the geometry options and the frame options of FrameOptions.
void add_frame_options(CLI::App& app, FrameOptions& options);

/// --config FILE: TOML (.toml) or JSON (.json) whose keys are the long options without their
/// dashes (`sensor = "hdl32"`, `cell = "4x64"`, `gamma-ref = 10`); the command line overrides
/// it. Returns the option, for add_config_option's callers to test whether it was given.
CLI::Option* add_config_option(CLI::App& app, std::string& path);
/// Gives every option of `app` that the command line left unset its value from the config
/// file. An unknown key, or a value the option rejects, is an error naming the file and key.
/// Applying a file twice changes nothing more: the second time every key has its value.
Status apply_config_file(CLI::App& app, const std::string& path);
/// True when the option `name` ("--rows") received a value from the command line or the
/// config file (so a sensor preset must not replace it).
bool given(const CLI::App& app, const std::string& name);

/// --cell --weights --gamma-ref --k --empty-cells.
struct MetricOptions {
  std::string cell = "8x64";
  std::string weights = "inverse-square";
  double gamma_ref = 0.0;
  CLI::Option* gamma_ref_option = nullptr;  // counts whether --gamma-ref was given
  double k = 1.0;
  std::string empty_cells = "skip";
  std::string intensity = "directional";  // how I and K combine (docs/METRIC.md section 4)
};
void add_metric_options(CLI::App& app, MetricOptions& options);
/// The configuration the options describe; names parsed, values not yet validated.
Result<MetricConfig> to_config(const MetricOptions& options);
/// Checks a configuration on its own, before the image it will score is known: against a grid
/// of exactly one cell, which every cell size divides.
Status validate_alone(const MetricConfig& config, const ImageGeometry& angles);

/// --backend --device.
struct BackendOptions {
  Backend backend = Backend::automatic;
  std::string device;
  /// Where frames go after a device error (no option: `validate` sets none, as it checks the
  /// device itself).
  std::optional<Backend> fallback = Backend::cpu;
};
/// Adds --backend (parsed by parse_backend; auto by default) and --device.
void add_backend_options(CLI::App& app, BackendOptions& options);

/// The inputs of every command that reads and scores frames: --config, the frame and metric
/// options. frame_loader.hpp's resolve_frame_inputs turns them into settings. Commands that
/// choose their own backends (calibrate, validate) take these alone.
struct FrameInputOptions {
  CLI::App* app = nullptr;  // the subcommand, to tell given options from defaults
  std::string config;
  FrameOptions frame;
  MetricOptions metric;
};
/// Adds --config and the frame and metric options, and remembers `app`.
void add_frame_input_options(CLI::App& app, FrameInputOptions& options);

/// The frame inputs plus --backend --device: the options of a command that scores with the
/// backend the user picks. frame_loader.hpp's resolve_scoring_options turns them into settings.
struct ScoringOptions : FrameInputOptions {
  BackendOptions backend;
};
/// Adds the frame input options, then the backend options.
void add_scoring_options(CLI::App& app, ScoringOptions& options);

/// Prints "lidarq: <message>" on stderr and returns kExitUsage.
int usage_error(const std::string& message);
/// Prints "lidarq: <message>" on stderr and returns kExitFailed.
int failed(const std::string& message);

/// The ScorerOptions of the backend options (validation layers when LIDARQ_VALIDATION=1).
ScorerOptions scorer_options(const BackendOptions& options);
/// Prints every validation message of the options' log; kExitValidation when there was one,
/// else `code`. Call after the scorer is destroyed (teardown messages come last).
int report_validation(const ScorerOptions& options, int code);

/// Makes the scorer (with the validation layers when LIDARQ_VALIDATION=1): a FallbackScorer of
/// the options' backend with the cpu fallback, so `auto` and a machine without Vulkan score on
/// cpu. Prints its warning, if any, once on stderr ("lidarq: warning: ...").
Result<std::unique_ptr<FallbackScorer>> make_cli_scorer(const BackendOptions& options,
                                                        const ScorerOptions& so);
/// Prints the scorer's warning about a switch to the fallback, once ("lidarq: warning: ...").
void print_fallback_warning(FallbackScorer& scorer);

/// Makes the scorer (make_cli_scorer), runs `body` with it, destroys it and then returns
/// kExitValidation if the layers said anything, else body's code. A scorer that cannot be made
/// is reported and gives kExitFailed.
int run_with_scorer(const BackendOptions& options,
                    const std::function<int(FallbackScorer&)>& body);

}  // namespace lidarq::cli
