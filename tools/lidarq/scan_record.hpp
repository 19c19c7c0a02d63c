#pragma once
// What `lidarq scan` adds to `lidarq score`'s record, and how a run checks the records it
// continues: shared by scan, merge and the Python fleet job (python/), so their outputs agree.

#include <string>

#include "record.hpp"
#include "scan_inputs.hpp"
#include "scan_journal.hpp"

namespace lidarq::cli {

/// The record of one frame: source, index, timestamp, then the rest as `lidarq score` has it.
Json sequence_record(const ScanInput& input, const Json& body);

/// The settings in which two records' "setup" objects differ, "key A there, B here; ...";
/// empty when they are equal.
std::string setup_differences(const Json& there, const Json& here);

/// --resume's check: every record already in `path` was made under this run's setup. A record
/// without one (an older lidarq) cannot be compared, so it is refused too: appending to it
/// could mix incomparable scores, and --force or another --output is the user's choice.
ScanJournal::Check same_setup(const std::string& path, const Json& setup);

}  // namespace lidarq::cli
