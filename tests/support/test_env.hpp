#pragma once
// What every test needs besides GoogleTest: where the real frames are, a scorer with the
// validation layers on, and a way to run the `lidarq` command and read what it printed.

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "lidarq/range_image.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/validation_log.hpp"

namespace lidarq {
/// gtest prints a Backend by its name.
inline void PrintTo(Backend backend, std::ostream* os) { *os << to_string(backend); }
}  // namespace lidarq

namespace lidarq::test {

/// ../shared/data (or $LIDARQ_DATA_DIR) joined with `relative`.
std::string data_path(const std::string& relative);
/// True when the real-data folder exists.
bool have_data();

/// A scorer of `backend` whose Vulkan instance (if any) reports into `log` (validation on).
std::unique_ptr<Scorer> make_checked_scorer(Backend backend,
                                            const std::shared_ptr<ValidationLog>& log);

/// A rows x cols image of random ranges (2-60 m) and intensities (0-1), the same for a seed;
/// with `hole_every` > 0 every hole_every-th pixel has no return.
RangeImage random_image(int rows, int cols, unsigned seed, int hole_every = 0);
/// A metric configuration with a x b cells, every other setting its default.
MetricConfig cells_of(int a, int b);

/// Fails the current test with every message in the log.
void expect_no_validation_messages(const ValidationLog& log);

/// The outcome of running a command.
struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
/// Runs `lidarq <args>` (args already shell-quoted as needed), capturing stdout and stderr.
CommandResult run_cli(const std::string& args);
/// The same for another tool built beside `lidarq` ("lidarq-monitor-replay").
CommandResult run_tool(const std::string& tool, const std::string& args);

/// `err` without the input checks' lines ("...; once per run]"): for tests of other stderr
/// output on synthetic frames, which the checks rightly find unlike any sensor's.
std::string without_input_warnings(const std::string& err);

/// This process's own scratch directory under the system temp dir, removed at exit.
std::string temp_dir();
/// The path of a fixture file named `name` in temp_dir().
std::string fixture(const std::string& name);

}  // namespace lidarq::test

/// Skips the test, with the reason, when ../shared/data is not there.
#define LIDARQ_REQUIRE_DATA()                                                             \
  do {                                                                                   \
    if (!::lidarq::test::have_data())                                                    \
      GTEST_SKIP() << "real LiDAR data not found at " << ::lidarq::test::data_path("") \
                   << " (set LIDARQ_DATA_DIR)";                                          \
  } while (0)
