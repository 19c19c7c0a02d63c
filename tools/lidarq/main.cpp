// `lidarq`: scores LiDAR frames for anomalies. One file per subcommand; this one registers them,
// parses the command line and turns parse errors into one line and exit code 2.

#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "lidarq/frame_setup.hpp"

int main(int argc, char** argv) {
  using namespace lidarq::cli;
  CLI::App app{"lidarq: scores LiDAR frames for anomalies by the spatial autocorrelation of "
               "their ranges, weighted by intensity"};
  app.set_version_flag("--version", std::string("lidarq ") + lidarq::lidarq_version());
  // Not require_subcommand(): CLI11 would then answer "a subcommand is required" to a
  // misspelt one instead of naming it.
  const std::vector<Command> commands = {add_score_command(app), add_scan_command(app),
                                         add_merge_command(app),
                                         add_demo_command(app),
                                         add_simulate_command(app),
                                         add_render_command(app), add_calibrate_command(app),
                                         add_devices_command(app), add_validate_command(app),
                                         add_info_command(app), add_monitor_command(app),
                                         add_replay_udp_command(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::string message = e.what();
    for (char& c : message)
      if (c == '\n') c = ' ';
    std::cerr << "lidarq: " << message << " (see lidarq --help)\n";
    return kExitUsage;
  }
  for (const auto& c : commands)
    if (c.app->parsed()) return c.run();
  // Named from the registrations, so a new subcommand is listed without touching this line.
  std::string names;
  for (std::size_t i = 0; i < commands.size(); ++i)
    names += (i == 0 ? "" : i + 1 == commands.size() ? " or " : ", ") + commands[i].app->get_name();
  return usage_error("a subcommand is required: " + names + " (see lidarq --help)");
}
