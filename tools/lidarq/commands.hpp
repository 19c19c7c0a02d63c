#pragma once
// The subcommands of `lidarq`, one file each; main.cpp registers them and runs the chosen one.

#include "options.hpp"

namespace lidarq::cli {

/// `lidarq score [options] FILE...`: one JSON record per frame on stdout (score.cpp).
Command add_score_command(CLI::App& parent);
/// `lidarq scan DIR|FILE... [options]`: a sequence scored resumably into JSON Lines (scan.cpp).
Command add_scan_command(CLI::App& parent);
/// `lidarq merge OUT PART...`: scan outputs run in parts joined, de-duplicated, in order
/// (merge.cpp).
Command add_merge_command(CLI::App& parent);
/// `lidarq demo`: the real frames of the data folder (or synthetic ones) in a table (demo.cpp).
Command add_demo_command(CLI::App& parent);
/// `lidarq simulate`: a labelled synthetic frame with noise models applied (simulate.cpp).
Command add_simulate_command(CLI::App& parent);
/// `lidarq render`: a frame's range image with its cell grid, low-I cells outlined (render.cpp).
Command add_render_command(CLI::App& parent);
/// `lidarq calibrate`: gamma-ref from nominal frames, as a config file (calibrate.cpp).
Command add_calibrate_command(CLI::App& parent);
/// `lidarq devices`: the Vulkan devices, their limits and which is picked (devices.cpp).
Command add_devices_command(CLI::App& parent);
/// `lidarq info FILE...`: a bag's topics, counts and time range; any source's summary (info.cpp).
Command add_info_command(CLI::App& parent);
/// `lidarq validate`: Vulkan scores against the reference, with a verdict (validate.cpp).
Command add_validate_command(CLI::App& parent);
/// `lidarq monitor --udp`: a live sensor stream through the health monitor.
Command add_monitor_command(CLI::App& parent);
/// `lidarq replay-udp`: a capture sent over UDP as a live sensor.
Command add_replay_udp_command(CLI::App& parent);

}  // namespace lidarq::cli
