#pragma once
// The verdict fields of a record (lidarq/calibration.hpp's Verdict), added by score and scan
// when a threshold is known (--threshold, or the calibration in --config).

#include <optional>

#include "lidarq/calibration.hpp"
#include "options.hpp"
#include "record.hpp"

namespace lidarq::cli {

/// Adds "threshold", "warn_threshold" (when the rule has one), "anomalous" (null when there is
/// no score to judge), "percentile" and "z_score" (with a calibration and a score), "level"
/// (0 OK, 1 WARN, 2 ERROR, 3 STALE) to a record.
void add_verdict(Json& record, const Verdict& verdict);

/// add_verdict for a record of `scored` (or, when null, of a frame that failed) when there is
/// a rule; nothing otherwise.
void add_verdict(Json& record, const std::optional<VerdictRule>& rule, const FrameScore* scored);

/// The rule of the command's --config and --threshold (given or not), its warning printed on
/// stderr. Errors are usage errors.
Result<std::optional<VerdictRule>> resolve_verdict_rule(const FrameInputOptions& inputs,
                                                        std::optional<double> threshold,
                                                        const FrameSetup& setup);

}  // namespace lidarq::cli
