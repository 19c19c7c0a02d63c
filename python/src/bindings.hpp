#pragma once
// What the files of the lidarq._lidarq module share: JSON records as Python objects, library
// errors as Python exceptions, NumPy arrays as the library's inputs, and the frame type that
// lidarq.frames() yields and a Scorer scores.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

#include "lidarq/calibration.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/point_rows.hpp"
#include "lidarq/result.hpp"
#include "record.hpp"

namespace CLI {
class App;
}

namespace lidarq::python {

namespace py = pybind11;
using cli::Json;

/// Options as (name as the CLI spells it, text as its flag takes it).
using OptionTexts = std::vector<std::pair<std::string, std::string>>;
/// A calibration as config-file entries (lidarq::calibration_entries).
using CalibrationEntries = std::vector<std::pair<std::string, std::vector<std::string>>>;

/// A JSON value as the Python value json.loads would give (dicts keep the record's key order).
py::object to_python(const Json& value);
/// A Python value (dict, list, str, number, bool, None) as JSON; TypeError for anything else.
Json from_python(py::handle value);

/// Creates the exception classes (lidarq.Error and its subclasses) in module `m`.
void add_exceptions(py::module_& m);
/// Raises the Python exception of an Error: its message unchanged, its code as `.code`.
[[noreturn]] void raise_error(const Error& error);
/// The value of a Result, or raise_error.
template <class T>
T value_or_raise(Result<T> result) {
  if (!result) raise_error(result.error());
  return std::move(result).value();
}
inline void check(const Status& status) {
  if (!status) raise_error(status.error());
}

/// Points from Python, read where they lie when they can be (float32, C order), else from a
/// float32 copy (the conversion rule of lidarq.score's docstring). Keeps the array alive.
struct PointsArg {
  py::array array;  // what the rows point into
  PointRows rows;
  bool copied = false;
};
/// Checks and, where the rule says so, converts `points`; ValueError for what it refuses.
PointsArg points_arg(py::handle points);

/// A range image from Python: (M, N) range and intensity under the rule for points.
RangeImage image_arg(py::handle range, py::handle intensity, const FrameSetup& setup);

/// One frame of an input, as lidarq.frames() yields it.
struct PyFrame {
  std::string source;  // the input's path
  std::string kind;    // the source's kind ("frame-file", "velodyne-pcap", ...)
  SourceFrame frame;
};

/// Adds what the record of a container's frame says about it (frame_index, timestamp, the
/// source's record_fields, warnings) as the CLI adds it; nothing for a plain frame file.
void add_frame_fields(Json& record, const PyFrame& frame);
/// add_frame_fields of an empty record.
Json frame_fields(const PyFrame& frame);

/// Registers lidarq._lidarq.Scorer (scorer.cpp).
void add_scorer(py::module_& m);
/// Registers lidarq._lidarq.Frame and frames() (frames.cpp).
void add_frames(py::module_& m);
/// Registers the fleet job's helpers: its plan, scan's journal and summary (fleet_support.cpp).
void add_fleet_support(py::module_& m);

/// What a call's options say beyond the setup (call_options.cpp).
struct CallOptions {
  SourceOptions sources;          // how containers are read
  OptionTexts source_args;        // the source options given (the config file's included)
  std::optional<double> threshold;           // --threshold, given or from the config file
  std::optional<VerdictRule> verdicts;       // the records' verdicts, when there is a rule
  std::optional<CalibrationEntries> calibration;  // the config file's calibration, if any
  std::string warning;            // the rule's warning (a calibration for another sensor)
};
/// The source options' names as the CLI spells them ("topic", "cut-azimuth", ...).
std::vector<std::string> source_option_names();
/// The config-file keys a Scorer handles besides the setup's (make_frame_setup's caller keys).
std::vector<std::string> scorer_config_keys();
/// Reads the source options and the threshold with scan's option code, then --config for those
/// not given; the verdict rule from the threshold and the calibration (`calibration` when
/// given, as a fleet worker gets it, else the config file's). `setup`: the setup options too
/// (--sensor decides a Velodyne decoder); `resolved`: their FrameSetup.
Result<CallOptions> call_options(const OptionTexts& setup, const OptionTexts& source,
                                 const std::string& config, std::optional<double> threshold,
                                 const std::optional<CalibrationEntries>& calibration,
                                 const FrameSetup& resolved);
/// The source options given to a parsed command line (or by its config file), as texts.
OptionTexts source_args(const CLI::App& app);
/// The calibration a config file holds, as entries (none for no file or no calibration keys).
Result<std::optional<CalibrationEntries>> config_calibration(const std::string& config);
/// The verdict rule of a threshold and a calibration's entries (read as from `config`, for
/// messages): what a fleet worker judges by.
Result<std::optional<VerdictRule>> verdict_rule(std::optional<double> threshold,
                                                const std::optional<CalibrationEntries>& calibration,
                                                const std::string& config);

/// The setup of keyword options (name, text as set_option reads it), a config file and an
/// elevation table: make_frame_setup's, the grid checked.
FrameSetup setup_of(const OptionTexts& options,
                    const std::string& config,
                    const std::optional<std::vector<double>>& elevation_table);

}  // namespace lidarq::python
