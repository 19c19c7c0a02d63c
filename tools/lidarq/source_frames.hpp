#pragma once
// Every input read through lidarq::open_frame_source, for every command that scores frames:
// a plain frame file is one frame (its record as it always was), a container (capture, bag)
// many, whose records add frame_index, timestamp, the source's record_fields and warnings.

#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/frame_reader.hpp"
#include "lidarq/frame_source.hpp"
#include "options.hpp"
#include "record.hpp"

namespace lidarq::cli {

/// The container options of the command line: --port, --meta, --calibration, --return,
/// --cut-azimuth.
struct SourceCli {
  SourceOptions options;
  std::string return_choice = "strongest";
};
/// Adds the container options (group "Captures").
void add_source_options(CLI::App& app, SourceCli& options);
/// The options to open sources with, --sensor's model (a Velodyne one decides the decoder)
/// included. A bad --return is a usage error.
Result<SourceOptions> source_options(const SourceCli& options, const FrameInputOptions& inputs);

/// One frame of an input, turned into its image (or why it could not be).
struct InputFrame {
  bool container = false;  // from a multi-frame source: the record says which frame
  int64_t frame_index = 0;
  std::optional<double> timestamp;
  std::string record_fields = "{}";
  std::vector<FrameWarning> warnings;
  Result<SetupFrame> image = Error{};
};

/// Reads every frame of `path` in order, from frame `first` on, and calls `body` with each
/// (a frame that could not be read or turned into its image included, as an error; a fatal
/// one ends the input). `body` returns false to stop. An input that cannot be opened at all is
/// one error frame. Plain files: labels attached as load_frame does. With `keep_points`, a
/// plain file's cloud is left unprojected for the device (lidarq::frame_points): its frame
/// holds the cloud, its image and warnings come once projected. With a `reader` (made for
/// `setup`), a container's clouds are projected on its projector, on its threads.
void for_each_frame(const std::string& path, const FrameSetup& setup,
                    const SourceOptions& options, int64_t first,
                    const std::function<bool(InputFrame&)>& body, bool keep_points = false,
                    FrameReader* reader = nullptr);

/// Merges a source's record_fields (a JSON object text) into a record, and its warnings as
/// "warnings": [{"kind", "message"}].
void add_fields_and_warnings(Json& record, const std::string& record_fields,
                             const std::vector<FrameWarning>& warnings);

/// Adds what a container frame's record says about it: "frame_index", "timestamp", the
/// source's record_fields and "warnings". Nothing for a plain frame file.
void add_source_fields(Json& record, const InputFrame& frame);

}  // namespace lidarq::cli
