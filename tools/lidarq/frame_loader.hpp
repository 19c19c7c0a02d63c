#pragma once
// A subcommand's frame inputs resolved into the run's lidarq::FrameSetup (the library does the
// resolving: lidarq/frame_setup.hpp), and what the records add about a frame's labels.

#include <CLI/CLI.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lidarq/frame_setup.hpp"
#include "options.hpp"
#include "record.hpp"

namespace lidarq::cli {

/// When a run checks that the cells divide the grid of the setup. Either way the
/// configuration is checked up front, and every frame once turned into its image.
enum class GridCheck {
  up_front,   // before the run (a usage error), unless every path is a .npy image, whose size
              // is known only once read
  per_frame,  // only per frame: every file whose image they do not divide fails
};

/// Applies --config to the command's other options, then makes the setup of the parsed
/// command line (lidarq::make_frame_setup) and checks it against `paths` (see GridCheck).
/// Errors are usage errors.
Result<FrameSetup> resolve_frame_inputs(FrameInputOptions& options,
                                        const std::vector<std::string>& paths,
                                        GridCheck grid = GridCheck::up_front);

/// resolve_frame_inputs, then checks that --backend names a backend this build has.
Result<FrameSetup> resolve_scoring_options(ScoringOptions& options,
                                           const std::vector<std::string>& paths,
                                           GridCheck grid = GridCheck::up_front);

/// True for .npy range images (case-insensitive).
bool is_range_image_file(const std::string& path);

/// A frame ready to score (lidarq::load_frame's).
using LoadedFrame = SetupFrame;

/// The setup as the "setup" object of a record.
Json setup_json(const FrameSetup& setup);

/// How many points of the cloud carry each class (empty without labels).
std::map<uint32_t, uint64_t> label_counts(const PointCloud& cloud);

/// Adds "labels": {"<class>": points} to a record when the cloud has labels.
void add_label_counts(Json& record, const PointCloud& cloud);

}  // namespace lidarq::cli
