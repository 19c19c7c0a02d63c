#pragma once
// Where the benchmark finds ../shared/data.

#include <cstdlib>
#include <string>

namespace lidarq::bench {

/// The data folder: $LIDARQ_DATA_DIR when set, else the one the build was configured with.
inline std::string data_dir() {
  const char* env = std::getenv("LIDARQ_DATA_DIR");
  return env && *env ? env : LIDARQ_DATA_DIR;
}

}  // namespace lidarq::bench
