#pragma once
// The verdict rule of a command line: the calibration in --config (written by `lidarq
// calibrate --out`) and --threshold, shared by `lidarq score`, `lidarq scan` and
// lidarq-monitor-replay so all three judge frames the same way (lidarq/calibration.hpp).

#include <optional>
#include <string>

#include "lidarq/calibration.hpp"
#include "lidarq/frame_setup.hpp"

namespace lidarq::cli {

/// The rule of `config_file`'s calibration (none when the path is empty or the file has no
/// calibration keys) and `threshold` (which wins over the calibration's thresholds). nullopt
/// when neither gives a threshold. A calibration made for another sensor preset than `setup`'s
/// is used all the same, with a one-line warning in `*warning`: its scores are another scale.
Result<std::optional<VerdictRule>> verdict_rule_of(const std::string& config_file,
                                                   std::optional<double> threshold,
                                                   const FrameSetup& setup, std::string* warning);

}  // namespace lidarq::cli
