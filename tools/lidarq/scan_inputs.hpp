#pragma once
// What `lidarq scan` scores: the frames named by directories, files and --files-from, in
// sequence order, each with its index in the sequence and its timestamp when known.

#include <optional>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::cli {

/// One frame of the sequence.
struct ScanInput {
  std::string path;
  int index = 0;                     // position in the whole sequence (before --every)
  std::optional<double> timestamp;   // seconds, from --timestamps
};

/// True for names read_frame reads (.bin .pcd.bin .csv .txt .pcd .ply .npy), by extension.
bool is_frame_file(const std::string& path);

/// The frames of `args` in order: a directory gives its frame files sorted by name (and its
/// subdirectories' with `recursive`), a file itself. `files_from` ("-" for stdin, empty for
/// none) adds one path per line after them. A path that does not exist is kept (it becomes an
/// error record); a directory without frame files is an error.
Result<std::vector<std::string>> expand_inputs(const std::vector<std::string>& args,
                                               const std::string& files_from, bool recursive);

/// Reads one timestamp per line (blank lines and '#' comments skipped); a line's last
/// whitespace-separated word is the number, so RADIATE's "Frame: 000018 Time: 1574859771.70"
/// and a bare "1574859771.70" both work.
Result<std::vector<double>> read_timestamps(const std::string& path);

/// The sequence with indices and timestamps (which must number as many as the paths), keeping
/// one frame in `every`.
Result<std::vector<ScanInput>> make_sequence(const std::vector<std::string>& paths,
                                             const std::vector<double>& timestamps, int every);

}  // namespace lidarq::cli
