#pragma once
// The frame setup's options on a command line: --config and one option per name of
// lidarq::setup_option_names(), each mapped as text onto the library's SetupRequest, so every
// tool (lidarq's subcommands, lidarq-monitor-replay) takes the same options, with the same
// precedence (command line > --config FILE > --sensor preset > the hdl64 default).

#include <CLI/CLI.hpp>

#include <map>
#include <string>

#include "lidarq/frame_setup.hpp"

namespace lidarq::cli {

/// The parsed setup options of one command.
struct SetupCli {
  CLI::App* app = nullptr;                    // to tell given options from absent ones
  std::string config;                         // --config FILE
  std::map<std::string, std::string> values;  // option name -> its text, when given
  bool labels = false;                        // --labels
};

/// Adds --config and every setup option to `app` (groups Config, Frames, Image geometry,
/// Metric), their help naming the hdl64 default.
void add_setup_options(CLI::App& app, SetupCli& options);

/// The request of the parsed command line: the setup options given as flags, --config as the
/// config file, and the app's other long options as keys the file may also hold. An option
/// whose text does not parse is an error naming it (--cell '8x' ...).
Result<SetupRequest> setup_request(const SetupCli& options);

/// Gives every option of `app` that is not a setup option and that the command line left
/// unset its value from the config file (the setup options are make_frame_setup's). A value
/// the option rejects is an error naming the file and key; unknown keys are left to
/// make_frame_setup, which names them.
Status apply_config_file(CLI::App& app, const std::string& path);

/// True when the option `name` ("--rows") received a value from the command line or the
/// config file.
bool given(const CLI::App& app, const std::string& name);

}  // namespace lidarq::cli
