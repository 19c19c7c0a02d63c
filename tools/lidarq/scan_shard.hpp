#pragma once
// `lidarq scan --shard I/N`: one of N disjoint parts of a sequence, so that N machines (a Slurm
// job array, GNU parallel) scan it together and `lidarq merge` joins their outputs.

#include <string>
#include <vector>

#include "lidarq/result.hpp"
#include "scan_inputs.hpp"

namespace lidarq::cli {

/// Part `index` of `count` (0 <= index < count).
struct Shard {
  int index = 0;
  int count = 1;
};

/// Parses "I/N" (I from 0, as $SLURM_ARRAY_TASK_ID of --array=0-(N-1)); an error naming the
/// text otherwise.
Result<Shard> parse_shard(const std::string& text);

/// The inputs of the shard: those at positions I, I+N, I+2N, ... of the sequence (after
/// --every). Deterministic, by input (a file is never split), and the N shards together hold
/// every input exactly once.
std::vector<ScanInput> shard_of(const std::vector<ScanInput>& sequence, Shard shard);

}  // namespace lidarq::cli
