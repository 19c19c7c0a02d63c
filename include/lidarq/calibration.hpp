#pragma once
// What "normal" is for one sensor under one setup, learnt from its nominal frames (clear
// weather, a working unit), and the verdict a frame's score gets against it.
//
// A score alone is not a decision: clear frames of one unit score 0.52-0.66, another unit's
// clear frames can sit far lower under the same preset. So thresholds come from the sensor's
// own nominal scores, at a chosen false-alarm rate (the share of nominal frames flagged), and a
// frame's verdict says how it compares: its threshold, anomalous or not, its percentile among
// the nominal frames, and a level as ROS diagnostic_msgs/DiagnosticStatus has it.
//
// Level rule (verdict()):
//   STALE (3)  no returns: a blocked or silent sensor, nothing to judge; or no frame at all
//              (unreadable, unscorable: judge_failure()).
//   ERROR (2)  score below the ERROR threshold (the one at the smallest false-alarm rate, or
//              --threshold), or a non-finite score (corrupt values).
//   WARN (1)   score below the WARN threshold (the one at the largest false-alarm rate), when
//              the rule has one.
//   OK (0)     otherwise.
// `anomalous` is "below the ERROR threshold" (true for non-finite frames too, as the Monitor
// counts them; absent for frames with no score to judge).

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lidarq/frame_setup.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// The nominal score distribution of one sensor and its thresholds.
struct Calibration {
  std::string model;   // the sensor: its preset name, or the model the data names
  std::string serial;  // the unit's serial number; empty when the data carries none
  std::size_t frames = 0;  // nominal frames the distribution comes from
  double median = 0.0;
  double mad = 0.0;  // median absolute deviation from the median
  /// The p-th percentile of the nominal scores for p = 0, 1, ..., 100 (linear interpolation
  /// between order statistics): the distribution, compact enough for a config file.
  std::vector<double> quantiles;
  std::vector<double> fpr;         // false-alarm rates, ascending
  std::vector<double> thresholds;  // thresholds[i]: the threshold at fpr[i] (ascending too)
};

/// The p-th percentile (0..100) of sorted values, interpolating between order statistics.
double percentile_of_sorted(const std::vector<double>& sorted, double p);

/// Nominal frames needed for a threshold at false-alarm rate `fpr` (0 < fpr < 1): enough that
/// at least one in 1/fpr falls below it, ceil(1/fpr) (100 for 0.01, 20 for 0.05).
std::size_t frames_needed(double fpr);

/// The threshold at false-alarm rate `fpr` of nominal scores: with n scores sorted ascending
/// and k = floor(fpr*n), midway between the k-th and the (k+1)-th smallest, so that exactly
/// the k lowest (k/n <= fpr) score below it (fewer on ties). Midway, not on the (k+1)-th: a
/// threshold equal to a nominal frame's score would flip that frame on a backend that agrees
/// with the reference to 1e-6. An error saying how many frames are needed when
/// n < frames_needed(fpr), or for an fpr outside (0, 1).
Result<double> threshold_at_fpr(std::vector<double> scores, double fpr);

/// The distribution of nominal scores (finite ones) and a threshold at each rate. Errors: no
/// scores, a rate outside (0, 1), too few scores for a rate (the message names every rate and
/// the frames each needs). Leaves model and serial empty.
Result<Calibration> calibrate_scores(std::vector<double> scores, std::vector<double> fprs);

/// Where `score` falls among the nominal scores, 0..100 (by the quantile table; 0 below the
/// lowest, 100 above the highest).
double nominal_percentile(const Calibration& calibration, double score);

/// (score - median) / (1.4826 MAD): the score in the nominal distribution's robust standard
/// deviations, comparable across units whose raw scores are not. NaN when the MAD is 0.
double nominal_z_score(const Calibration& calibration, double score);

/// The frame score `frame` would have under `config`'s intensity multiplier (γ_ref, k, mode,
/// empty cells), from its per-cell values: the same image scored again, without the scorer (I
/// does not depend on the multiplier). nullopt when the frame has no score.
std::optional<double> rescore(FrameScore frame, const MetricConfig& config);

/// ROS diagnostic_msgs/DiagnosticStatus levels.
enum class DiagnosticLevel : uint8_t { ok = 0, warn = 1, error = 2, stale = 3 };
/// "OK", "WARN", "ERROR", "STALE".
const char* to_string(DiagnosticLevel level);

/// What frames are judged against: an ERROR threshold, maybe a WARN one, maybe the nominal
/// distribution (for percentiles and z-scores).
struct VerdictRule {
  double error_below = 0.0;
  std::optional<double> warn_below;  // > error_below when set
  std::optional<Calibration> calibration;
};

/// The rule of a calibration (ERROR at its smallest rate's threshold, WARN at its largest's
/// when it has two or more), or of `threshold` alone (ERROR below it; the calibration, when
/// given too, still gives percentiles). nullopt when neither gives a threshold (a
/// calibration made with --fpr none has none); an error for a threshold that is not finite.
Result<std::optional<VerdictRule>> make_verdict_rule(const std::optional<Calibration>& calibration,
                                                     std::optional<double> threshold);

/// One frame's verdict.
struct Verdict {
  double threshold = 0.0;              // the ERROR threshold
  std::optional<double> warn_threshold;
  std::optional<bool> anomalous;       // unset: no score to judge (no returns)
  std::optional<double> percentile;    // with a calibration and a score
  std::optional<double> z_score;       // with a calibration (MAD > 0) and a score
  DiagnosticLevel level = DiagnosticLevel::ok;
};

/// The verdict of a scored frame (status and score as the scorer gives them).
Verdict verdict(const VerdictRule& rule, FrameStatus status, std::optional<double> score);
/// The verdict of a frame that could not be read or scored: STALE, nothing judged.
Verdict judge_failure(const VerdictRule& rule);

/// The config-file keys of a calibration: "calibration-model", "calibration-serial",
/// "calibration-frames", "calibration-median", "calibration-mad", "calibration-quantiles",
/// "calibration-fpr", "calibration-thresholds". make_frame_setup leaves them to
/// read_calibration.
bool is_calibration_key(const std::string& key);
/// The calibration as config entries (key -> values as text, a list for the vectors), in the
/// order above; serial left out when empty. read_calibration reads them back.
std::vector<std::pair<std::string, std::vector<std::string>>> calibration_entries(
    const Calibration& calibration);
/// The calibration a config file holds (nullopt when it has none of its keys). Errors name the
/// file and the key: a missing key, a value that does not parse, lists of different lengths.
Result<std::optional<Calibration>> read_calibration(const ConfigFile& file);

}  // namespace lidarq
