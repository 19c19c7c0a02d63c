#pragma once
// Files that hold many frames (packet captures, ROS bags): opened once and read one frame at a
// time, in order, in bounded memory. The commands (score, scan, render, calibrate, the replay,
// the Python bindings) read every input through a FrameSource; a plain frame file (.bin, .pcd,
// .npy, ...) is a source of one frame. Each container format lives in its own folder of src/io/
// and registers itself in src/io/frame_source.cpp.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/bag.hpp"
#include "lidarq/capture.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

// FrameWarning: lidarq/frame_warning.hpp (through frame_setup.hpp).

/// One frame of a source, with what the record says about where it came from.
struct SourceFrame {
  Frame frame;                      // points, or a sensor-native range image (captures)
  int64_t frame_index = 0;          // 0-based within the source
  std::optional<double> timestamp;  // seconds: sensor time (captures), header stamp (bags)
  /// A JSON object whose members the frame's record carries besides the score (e.g. "sensor",
  /// "completeness", "topic", "frame_id"); "{}" for none. Made by the source, merged into the
  /// record as it is, so every entry point (CLI, replay, Python) reports the same fields.
  std::string record_fields = "{}";
  /// What is wrong with this frame that did not stop it being scored (a partial rotation,
  /// missing packets): the record lists them under "warnings".
  std::vector<FrameWarning> warnings;
};

/// A frame that could not be read: its index, and why. The source goes on with the next frame
/// unless `fatal` (a truncated or corrupt container: nothing after it can be trusted).
struct SourceError {
  int64_t frame_index = 0;
  Error error;
  bool fatal = false;
  std::string record_fields = "{}";  // as SourceFrame's (topic, where the file stopped)
};

/// How container inputs are read; the format's own options live in its header.
struct SourceOptions {
  CaptureOptions capture;  // packet captures (lidarq/capture.hpp)
  BagOptions bag;          // ROS recordings (lidarq/bag.hpp)
};

/// An open input, read front to back.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// The next frame; std::nullopt once the source is exhausted (and after a fatal error).
  virtual std::optional<Result<SourceFrame>> next() = 0;
  /// next() into `frame`: true when it holds the next frame, false once the source is
  /// exhausted. The source may keep the buffers `frame` held (its cloud's or image's arrays,
  /// record_fields, warnings) for a later frame, so a stream read into one SourceFrame from a
  /// source that recycles (captures, bags) allocates nothing once its buffers have grown. The
  /// default moves next()'s frame in.
  virtual Result<bool> next_into(SourceFrame& frame);
  /// Set when next() returned an Error: which frame it was, and whether reading can go on.
  virtual const std::optional<SourceError>& last_error() const = 0;
  /// What the source is, for records and `lidarq info`: "frame-file", "velodyne-pcap",
  /// "ouster-pcap", "ros1-bag", "mcap", "rosbag2-sqlite", ...
  virtual std::string kind() const = 0;
  /// Skips frames until frame_index `index` is next (render --frame K, resume). The default
  /// reads and drops them; a source with an index may seek.
  virtual Status skip_to(int64_t index);
  /// What `lidarq info` prints about the whole input, as a JSON object text: at least "kind";
  /// bags add topics, types, counts and time range, captures sensors, ports and frames. The
  /// default is {"kind": kind()}. May read the file's index (not the frames).
  virtual Result<std::string> summary_json();

 protected:
  /// next() for a source whose reading path is next_into: a fresh frame read into.
  std::optional<Result<SourceFrame>> next_of_next_into();
};

/// True for names that hold many frames and are read only through open_frame_source
/// (.pcap, .pcapng, .bag, .mcap, .db3, and a rosbag2 directory with metadata.yaml).
bool is_container_file(const std::string& path);

/// Opens any input lidarq reads: a container by its name and magic bytes, else a plain frame
/// file (a source of one frame, read with lidarq::read_frame under `setup`). Errors name the
/// file.
Result<std::unique_ptr<FrameSource>> open_frame_source(const std::string& path,
                                                       const FrameSetup& setup,
                                                       const SourceOptions& options = {});

}  // namespace lidarq
