#pragma once
// The JSON record `lidarq score` prints for each frame: a scored frame or an error.

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "lidarq/backend.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/result.hpp"

namespace lidarq::cli {

using Json = nlohmann::ordered_json;  // keys in the order the record is documented

/// What happened to a frame's points before scoring.
struct PointCounts {
  uint64_t points_in = 0;
  uint64_t points_used = 0;
  uint64_t out_of_fov = 0;
  uint64_t invalid = 0;
};

/// Where a score came from, for the record.
struct ScoreContext {
  const MetricConfig* config = nullptr;
  Backend backend = Backend::cpu;  // the one that produced the frame
  std::string device;
  const BackendChoice* choice = nullptr;  // what --backend became and why
  bool cells = false;  // include the per-cell arrays
  const Json* setup = nullptr;  // the run's setup_json, for "setup" and "lidarq_version"
  bool device_projection = false;  // "projection": the device built the image, not the host
};

/// {"source", "status", "score", "grid", ..., "setup", "lidarq_version", "cells"?} for a
/// scored frame.
Json frame_record(const std::string& source, const FrameScore& frame, const PointCounts& counts,
                  const ScoreContext& context);

/// {"source", "status": "error", "error", "error_code", "backend_choice"?, "setup"?,
/// "lidarq_version"?} for a frame that could not be scored (what --backend became when
/// `choice` is given, the setup and version when `setup` is).
Json error_record(const std::string& source, const Error& error, const Json* setup = nullptr,
                  const BackendChoice* choice = nullptr);

/// Adds "warnings" (the input checks' findings, [] for none) and "trouble" (where the low cells
/// and the pixels without returns are: lidarq/trouble_map.hpp) to a scored frame's record.
void add_input_findings(Json& record, const SetupFrame& frame, const FrameScore& score,
                        const MetricConfig& config);

/// Adds "setup" and "lidarq_version" to a record.
void add_provenance(Json& record, const Json& setup);

/// A number, or null for NaN and infinities (JSON has no such numbers).
Json number_or_null(double value);

}  // namespace lidarq::cli
