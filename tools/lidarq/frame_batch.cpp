// Shared setup of render, calibrate and validate (see frame_batch.hpp).

#include "frame_batch.hpp"

#include <iostream>

namespace lidarq::cli {

void add_frame_batch_options(CLI::App& app, FrameBatchOptions& options) {
  add_config_option(app, options.config);
  add_frame_options(app, options.frame);
  add_metric_options(app, options.metric);
}

Result<FrameBatch> prepare_batch(CLI::App& app, FrameBatchOptions& options) {
  FrameBatch batch;
  auto frames = resolve_frame_options(app, options.config, options.frame, options.metric);
  if (!frames) return frames.error();
  batch.frames = std::move(frames).value();
  auto config = to_config(options.metric);
  if (!config) return config.error();
  batch.config = *config;
  // .npy images bring their own size: checked per file, against the angles alone here.
  LIDARQ_TRY(validate_alone(batch.config, batch.frames.geometry));
  return batch;
}

Result<LoadedFrame> load_checked(const std::string& path, const FrameBatch& batch) {
  auto frame = load_frame(path, batch.frames);
  if (!frame) return frame.error();
  if (auto ok = validate(batch.config, frame->image.geometry); !ok)
    return ok.error().with_context(path);
  return frame;
}

int failed(const std::string& message) {
  std::cerr << "lidarq: " << message << '\n';
  return kExitFailed;
}

}  // namespace lidarq::cli
