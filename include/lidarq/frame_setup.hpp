#pragma once
// The frame setup: everything besides the frame itself that decides its score (the image grid,
// where rows come from, the metric's configuration, how files are read), resolved in one
// place from a request, and the one way to turn a frame into the range image to score.
//
// Every entry point (the lidarq subcommands, the Monitor, the replay, bindings, fleet runners)
// maps its options onto a SetupRequest and calls make_frame_setup. Where a value comes from,
// first match wins:
//   1. the request's flags (SetupRequest::flags: the command line, keyword arguments),
//   2. the config file (SetupRequest::config_file, TOML or JSON, the same option names),
//   3. the sensor preset (--sensor; or the elevation table of --elevations),
//   4. the built-in default: the `hdl64` preset, its cell included.
// So a request that names nothing gives exactly the setup of `sensor = "hdl64"`, and says so
// (FrameSetup::sensor is "hdl64"). Without a sensor, --rows, --fov-up or --fov-down describe a
// grid of uniform rows instead of hdl64's beams: the sensor is then "custom".

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "lidarq/extrinsic.hpp"
#include "lidarq/frame_warning.hpp"
#include "lidarq/geometry.hpp"
#include "lidarq/io.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// The sensor preset a request that names none gets.
inline constexpr const char* kDefaultSensor = "hdl64";
/// FrameSetup::sensor when the beams are not a preset's (an elevation table, uniform rows).
inline constexpr const char* kCustomSensor = "custom";

/// Where a point's image row comes from.
enum class RowsFrom {
  elevation,  // its elevation: the nearest beam (or uniform row)
  ring,       // its `ring` field, through the sensor's ring convention
};
const char* to_string(RowsFrom r);
/// Parses a --rows-from value; nullopt for an unknown name.
std::optional<RowsFrom> parse_rows_from(const std::string& s);

/// A cell of a x b pixels.
struct CellSize {
  int rows = 0;
  int cols = 0;
  bool operator==(const CellSize&) const = default;
};
/// Parses "AxB" (A, B positive integers; 'x' or 'X'); nullopt otherwise.
std::optional<CellSize> parse_cell(std::string_view s);

/// The options of a setup, each unset unless given. Named by their long option without dashes
/// (setup_option_names), so command lines, config files and keyword arguments share one table.
struct SetupOptions {
  std::optional<std::string> sensor;      // a preset name (sensor_names())
  std::optional<std::string> elevations;  // a file of beam elevations, one per line
  /// Beam elevations given as values instead of a file (bindings; a setup read back from JSON).
  std::optional<std::vector<double>> elevation_table;
  std::optional<int> rows;
  std::optional<int> cols;
  std::optional<double> fov_up;
  std::optional<double> fov_down;
  std::optional<double> az_min;
  std::optional<double> az_max;
  std::optional<RowsFrom> rows_from;
  std::optional<bool> labels;         // attach SemanticKITTI .label files
  std::optional<BinFields> fields;    // unset: xyzir for .pcd.bin, else xyzi
  std::optional<CellSize> cell;
  std::optional<Weights> weights;
  std::optional<double> gamma_ref;
  std::optional<double> k;
  std::optional<EmptyCells> empty_cells;
  std::optional<IntensityMode> intensity;
  /// The PCD/PLY or ROS PointCloud2 field read as intensity (--intensity-field); Ouster
  /// captures: signal or reflectivity.
  std::optional<std::string> intensity_field;
  std::optional<Extrinsic> extrinsic;  // the sensor's pose in the data's frame
};

/// The option names set_option takes, in --help order: "sensor", "elevations", "rows", "cols",
/// "fov-up", "fov-down", "az-min", "az-max", "rows-from", "labels", "fields", "cell",
/// "weights", "gamma-ref", "k", "empty-cells", "intensity", "intensity-field", "extrinsic".
const std::vector<std::string>& setup_option_names();
/// True for a name of setup_option_names().
bool is_setup_option(const std::string& name);
/// Sets option `name` from its text as a command line or config file gives it ("4x64",
/// "true", "10.5"). An unknown name or a value that does not parse is an error naming both.
Status set_option(SetupOptions& options, const std::string& name, const std::string& value);
/// The options that are set, as (name, text) pairs that set_option reads back to the same
/// values (numbers in round-trip precision). elevation_table is not text: it is left out.
std::vector<std::pair<std::string, std::string>> option_texts(const SetupOptions& options);
/// `over` where it sets a value, else `under`.
SetupOptions merge(const SetupOptions& over, const SetupOptions& under);

/// A config file's entries in file order: key -> the values (a list gives several).
struct ConfigFile {
  std::string path;
  std::vector<std::pair<std::string, std::vector<std::string>>> entries;
};
/// Reads a TOML (.toml) or JSON (.json) file of option values. Errors name the file (and the
/// key or line).
Result<ConfigFile> read_config_file(const std::string& path);

/// What a caller asks for.
struct SetupRequest {
  SetupOptions flags;       // win over everything
  std::string config_file;  // empty: none
  /// Keys of the config file that the caller handles itself (a subcommand's other options,
  /// such as "backend"); any other key that is not a setup option is an error.
  std::vector<std::string> caller_keys;
};

/// The resolved setup, fixed for a run. Cheap to copy (a few small vectors). Made by
/// make_frame_setup (or default_frame_setup()); a default-constructed one is not a sensor's
/// (its sensor is empty) and is only for filling in by hand, as tests of a tiny grid do.
struct FrameSetup {
  std::string sensor;           // the preset's name, or kCustomSensor
  /// "preset" (the sensor's beam table), "uniform" (evenly spaced rows) or "table" (beam
  /// elevations from a file or the request).
  std::string beams = "preset";
  std::string elevations_file;  // the --elevations file, when the beams come from one
  ImageGeometry geometry;       // what clouds are projected onto
  RowsFrom rows_from = RowsFrom::elevation;
  std::optional<RingMapping> rings;  // set when rows come from rings
  MetricConfig metric;
  ReadOptions read;             // read.image_geometry is `geometry` (.npy angles)
  std::optional<BinFields> fields;  // as requested; unset: by file name
  bool labels = false;
  double intensity_max = 1.0;   // the preset's intensity scale; 0 for a custom sensor
  /// The field read as intensity, as --intensity-field named it; empty: the input's default.
  std::string intensity_field;
  /// Set: points are moved from the data's frame into the sensor's before projection.
  std::optional<Extrinsic> extrinsic;
  CellSize cell() const { return {metric.cell_rows, metric.cell_cols}; }
};

/// Resolves a request: reads the config file, applies the precedence above and checks the
/// result (the metric configuration on its own; check_grid checks it against the image).
/// Errors are one line naming the option, or the file and key; also a flag --intensity-field
/// other than the config's when the config's gamma-ref (a mean of its field) would apply to it.
Result<FrameSetup> make_frame_setup(const SetupRequest& request);
/// The flags merged over the config file's values: what the request set itself, before any
/// preset or default (for writing a config that reproduces it).
Result<SetupOptions> requested_options(const SetupRequest& request);
/// The setup of `sensor = "hdl64"`: what a request that names nothing gets.
const FrameSetup& default_frame_setup();

/// Checks that the setup's cells divide its image grid.
Status check_grid(const FrameSetup& setup);

/// The setup as one JSON object (snake_case keys, documented in docs/METRIC.md section 8):
/// sensor, beams, rows, cols, fov_up, fov_down, az_min, az_max, cell, weights, intensity,
/// gamma_ref (null: multiplier off), k, empty_cells, rows_from, fields ("auto" when by file
/// name), plus elevations (the beam table) when the beams are a table. Records carry it as
/// their "setup"; frame_setup_from_json reads it back to an equal setup.
std::string to_json(const FrameSetup& setup);
/// Reads a to_json object back (labels off). Errors name the key.
Result<FrameSetup> frame_setup_from_json(const std::string& json);

/// A frame turned into the image to score.
struct SetupFrame {
  RangeImage image;
  ProjectionStats stats;  // for range images: points_in = points_used = pixels with a return
  bool projected = true;  // false for range images (their size comes from the array)
  std::optional<PointCloud> cloud;  // the points, when the setup attaches labels
  /// What the input checks found wrong with the frame (input_checks.hpp): records list them.
  std::vector<FrameWarning> warnings;
};
/// Projects a cloud under the setup (moved into the sensor frame first when it has an
/// extrinsic; rows from rings when it says so), checks the grid and runs the input checks
/// (check_input): a cloud without usable intensity is an error when the multiplier is on.
Result<SetupFrame> frame_image(const PointCloud& cloud, const FrameSetup& setup);
/// frame_image without the projection, for a scorer that projects on the device
/// (FallbackScorer::start_points): the cloud moved into the sensor frame and its intensity
/// checked, kept in out.cloud; the image, statistics and warnings (check_cloud) come once it is
/// projected. Rows from elevation only: a setup with rings is an error.
Result<SetupFrame> frame_points(PointCloud cloud, const FrameSetup& setup);
/// Takes a range image as it is (a .npy frame) and checks the grid against its size.
Result<SetupFrame> frame_image(RangeImage image, const FrameSetup& setup);
/// Reads `path` as the setup says (its field layout; a .npy image gets the setup's angles:
/// its beam table when the image has that many rows, else uniform rows over the field of
/// view), without projecting it: for callers that project elsewhere (the Monitor).
Result<Frame> read_frame(const std::string& path, const FrameSetup& setup);
/// read_frame, then attaches its labels when the setup asks (label_path_for) and turns it into
/// its image as above. Errors name the file.
Result<SetupFrame> load_frame(const std::string& path, const FrameSetup& setup);

/// Where labels are looked for: NAME.label beside `path`, else ../labels/NAME.label
/// (SemanticKITTI's velodyne/ + labels/ layout); the first that exists, or the first when
/// neither does (so the error names it).
std::string label_path_for(const std::string& path);

/// This build's version (the CMake project version), for records.
const char* lidarq_version();

}  // namespace lidarq
