#pragma once
// What a finished scan leaves besides its records: the summary (counts per status, frames
// scoring below --threshold), the CSV table and the score timeline, each built from every
// record of the output (resumed runs included).

#include <optional>
#include <string>
#include <vector>

#include "lidarq/plot.hpp"
#include "record.hpp"

namespace lidarq::cli {

/// The records sorted by their "index" (the sequence order).
std::vector<Json> by_index(std::vector<Json> records);

/// {"frames", "status": {name: count}, "backends": {name: count}, "levels"?: {"OK", "WARN",
///  "ERROR", "STALE": count} and "anomalous"? (records with verdicts), "threshold"?,
///  "below_threshold": [{"index", "source", "score", "timestamp"?}]}.
Json summarize(const std::vector<Json>& records, std::optional<double> threshold);

/// The summary as a few lines for stderr.
std::string summary_text(const Json& summary);

/// index,timestamp,source,status,score,cells_occupied,points_in,points_used,backend,device,
/// error: one row per record, empty fields where a record has no value.
std::string records_csv(const std::vector<Json>& records);

/// The y range every timeline shows (widened only for a score outside it).
inline constexpr double kTimelineYMin = -0.25;
inline constexpr double kTimelineYMax = 1.0;

/// The score over the sequence (x: seconds since the first frame when every record has a
/// timestamp, else the frame index), with the threshold as a horizontal line, frames below it
/// (or "anomalous": true) marked in red, and a gap at each frame without a score.
plot::LinePlot timeline(const std::vector<Json>& records, std::optional<double> threshold,
                        const std::string& title);

}  // namespace lidarq::cli
