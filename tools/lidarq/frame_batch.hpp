#pragma once
// The setup the picture and check commands (render, calibrate, validate) share: frame and
// metric options resolved and checked once per run, then frames loaded and checked per file.

#include <string>

#include "frame_loader.hpp"

namespace lidarq::cli {

/// What every file of a run is loaded and scored with.
struct FrameBatch {
  FrameSettings frames;
  MetricConfig config;
};

/// --config, the frame options and the metric options, as these commands all take them.
struct FrameBatchOptions {
  std::string config;
  FrameOptions frame;
  MetricOptions metric;
};
void add_frame_batch_options(CLI::App& app, FrameBatchOptions& options);

/// Resolves the options and checks the configuration against the grid. The error is a usage
/// error (bad options, reported before any file).
Result<FrameBatch> prepare_batch(CLI::App& app, FrameBatchOptions& options);

/// Loads a frame; a .npy image, whose size comes from the array, is checked against the
/// cells here. Errors name the file.
Result<LoadedFrame> load_checked(const std::string& path, const FrameBatch& batch);

/// Prints "lidarq: <message>" on stderr and returns kExitFailed.
int failed(const std::string& message);

}  // namespace lidarq::cli
