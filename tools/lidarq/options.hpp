#pragma once
// Option groups shared by the subcommands (the frame setup's, backend) and the exit codes every
// subcommand uses. The frame setup's options and their precedence (command line > --config
// FILE > --sensor preset > the hdl64 default) are lidarq::make_frame_setup's; this file only
// maps the command line onto them (tools/common/setup_cli.hpp).

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "lidarq/bag.hpp"
#include "lidarq/result.hpp"
#include "lidarq/fallback_scorer.hpp"
#include "lidarq/scorer.hpp"
#include "setup_cli.hpp"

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

/// Adds --projection host|device|auto (score, scan): where clouds are projected.
void add_projection_option(CLI::App& app, Projection& projection);
/// Whether the run's clouds go to the device (FallbackScorer::start_points) under --projection:
/// auto decides by the device (projects_on_device); device is a usage error with a backend
/// other than vulkan or rows from rings, and the host's after the scorer fell back to cpu.
Result<bool> use_device_projection(Projection projection, const FallbackScorer& scorer,
                                   const FrameSetup& setup);

/// The inputs of every command that reads and scores frames: --config and the setup options
/// (tools/common/setup_cli.hpp). frame_loader.hpp's resolve_frame_inputs turns them into the
/// run's FrameSetup. Commands that choose their own backends (calibrate, validate) take these
/// alone.
struct FrameInputOptions {
  SetupCli setup;
  BagOptions bag;  // --topic: the SourceOptions::bag of the run's open_frame_source
};
/// Adds --config and the setup options.
void add_frame_input_options(CLI::App& app, FrameInputOptions& options);

/// The frame inputs plus --backend --device: the options of a command that scores with the
/// backend the user picks.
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
