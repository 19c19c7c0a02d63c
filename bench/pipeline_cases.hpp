#pragma once
// What users run, timed: project/<sensor>/<path> (a cloud to its image) and
// e2e/<input>/<sensor>/<backend>[/pipelined] (read -> project -> score of files on disk).

namespace lidarq::bench {

/// Registers the project/ and e2e/ cases (none without the real frames).
void register_pipeline_cases();

}  // namespace lidarq::bench
