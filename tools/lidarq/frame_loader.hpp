#pragma once
// One way for every subcommand to turn a file into a range image ready to score: the frame
// options resolved once per run (sensor preset, elevation table, ring mapping, config file),
// then read + label + project per file.

#include <CLI/CLI.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/projection.hpp"
#include "options.hpp"
#include "record.hpp"

namespace lidarq::cli {

/// The frame options resolved for a run: what load_frame needs, fixed for every file.
struct FrameSettings {
  ImageGeometry geometry;
  std::optional<RingMapping> rings;  // set: rows from each point's ring (--rows-from ring)
  ReadOptions read;
  bool labels = false;      // attach each .bin's SemanticKITTI .label
  bool keep_cloud = false;  // keep the points in LoadedFrame::cloud even without labels
  std::string sensor;       // the preset's name, empty without --sensor
  double intensity_max = 0;  // the preset's intensity scale, 0 without --sensor
};

/// Resolves the frame options of a parsed command: applies --config (when `config_path` is
/// not empty) to every option the command line left unset, then the --sensor preset or the
/// --elevations table to the geometry and cell options still unset, and checks the result.
/// Precedence: command line > config file > sensor preset > built-in default.
Result<FrameSettings> resolve_frame_options(CLI::App& app, const std::string& config_path,
                                            FrameOptions& frame, MetricOptions& metric);

/// Everything fixed for a run that scores frames.
struct ScoringSettings {
  FrameSettings frames;
  MetricConfig config;
};

/// When a run checks that the cells divide the grid of the frame options. Either way the
/// configuration is checked up front, and every frame by check_image_size once loaded.
enum class GridCheck {
  up_front,   // before the run (a usage error), unless every path is a .npy image, whose size
              // is known only once read
  per_frame,  // only by check_image_size: every file whose image they do not divide fails
};

/// Resolves the inputs of a command that scores `paths`: the frame options as above and the
/// metric configuration, checked (see GridCheck). Errors are usage errors.
Result<ScoringSettings> resolve_frame_inputs(FrameInputOptions& options,
                                             const std::vector<std::string>& paths,
                                             GridCheck grid = GridCheck::up_front);

/// resolve_frame_inputs, then checks that --backend names a backend this build has.
Result<ScoringSettings> resolve_scoring_options(ScoringOptions& options,
                                                const std::vector<std::string>& paths,
                                                GridCheck grid = GridCheck::up_front);

/// True for .npy range images (case-insensitive).
bool is_range_image_file(const std::string& path);

/// A frame ready to score.
struct LoadedFrame {
  RangeImage image;
  ProjectionStats stats;  // for .npy images: points_in = points_used = pixels with a return
  bool projected = true;  // false for .npy range images (their size comes from the array)
  std::optional<PointCloud> cloud;  // with labels or keep_cloud
};

/// Reads `path`, attaches its labels when asked, and projects it. Errors name the file.
Result<LoadedFrame> load_frame(const std::string& path, const FrameSettings& settings);

/// Checks that the cells divide the frame's image (a .npy image brings its own size). The
/// error names the file.
Status check_image_size(const LoadedFrame& frame, const MetricConfig& config,
                        const std::string& path);

/// load_frame, then check_image_size: a frame the run's configuration can score, or why not.
Result<LoadedFrame> load_scorable_frame(const std::string& path, const ScoringSettings& settings);

/// Where --labels looks for the labels of `path`: NAME.label beside it, else
/// ../labels/NAME.label (SemanticKITTI's velodyne/ + labels/ layout); the first that exists,
/// or the first when neither does (so the error names it).
std::string label_path_for(const std::string& path);

/// How many points of the cloud carry each class (empty without labels).
std::map<uint32_t, uint64_t> label_counts(const PointCloud& cloud);

/// Adds "labels": {"<class>": points} to a record when the cloud has labels.
void add_label_counts(Json& record, const PointCloud& cloud);

}  // namespace lidarq::cli
