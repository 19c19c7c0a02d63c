#pragma once
// The metric's configuration and results, and the per-cell rules every backend shares
// (docs/METRIC.md is the definition; this header and src/core/metric.cpp follow it).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/geometry.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

enum class Weights {
  inverse_square,  // w_ij = 1 / angular distance^2 between pixel centres (the default)
  uniform,         // w_ij = 1: I = -1/(n-1) for every non-constant cell, a density measure
};

enum class EmptyCells {
  skip,  // the score is the mean over occupied cells (the default)
  zero,  // the paper's literal 1/(VH) sum, empty cells counting 0
};

enum class IntensityMode {
  paper,        // K * I, exactly as the paper writes it: for I > 0 a dim cell looks *cleaner*
  directional,  // K * I for I < 0, I / K for I >= 0: a dim cell always moves toward anomalous
};

/// Everything that defines a score besides the image itself. The member defaults are the
/// metric's own, for calling a Scorer directly; no entry point uses the cell's: each takes its
/// configuration from a FrameSetup (frame_setup.hpp), whose cell is the sensor preset's
/// (hdl64's 4x64 by default).
struct MetricConfig {
  int cell_rows = 8;   // a: pixels per cell vertically
  int cell_cols = 64;  // b: pixels per cell horizontally
  Weights weights = Weights::inverse_square;
  std::optional<double> gamma_ref;  // reference intensity; unset: multiplier off (K = 1)
  double k = 1.0;                   // multiplier scale, >= 0
  EmptyCells empty_cells = EmptyCells::skip;
  IntensityMode intensity = IntensityMode::directional;  // docs/EVALUATION.md section 6
};

const char* to_string(Weights w);
const char* to_string(EmptyCells e);
const char* to_string(IntensityMode m);
/// Parses a --weights / --empty-cells / --intensity value; nullopt for an unknown name.
std::optional<Weights> parse_weights(const std::string& s);
std::optional<EmptyCells> parse_empty_cells(const std::string& s);
std::optional<IntensityMode> parse_intensity_mode(const std::string& s);

/// Checks the configuration on its own and against the image it will score (cells divide it).
Status validate(const MetricConfig& config, const ImageGeometry& geometry);

/// The V x H grid of a x b cells over an image.
struct GridShape {
  int rows = 0;       // V
  int cols = 0;       // H
  int cell_rows = 0;  // a
  int cell_cols = 0;  // b
  int cells() const { return rows * cols; }
  int cell_pixels() const { return cell_rows * cell_cols; }
};
GridShape grid_shape(const MetricConfig& config, const ImageGeometry& geometry);

/// Moran's I of one cell from its sums: n valid pixels, numerator sum_{i!=j} w_ij z_i z_j,
/// weight sum W, denominator sum z_i^2 (z centred on the cell mean), and whether every range
/// is equal. Applies the special cases: n = 0 -> NaN (empty), n <= 2 -> -1, constant -> +1.
double moran_from_sums(int64_t n, double numerator, double weight_sum, double denominator,
                       bool all_equal);

/// The intensity multiplier K of a cell with mean intensity `mean_intensity` (1 when the
/// configuration has no gamma_ref).
double intensity_multiplier(double mean_intensity, const MetricConfig& config);

/// How a cell's I and K (>= 1) combine into its contribution to the score (docs/METRIC.md 4).
double combine(double moran, double multiplier, IntensityMode mode);

enum class FrameStatus {
  ok,          // a finite score
  no_returns,  // no pixel has a return: a blocked or dead sensor; score null
  non_finite,  // some cell's value is NaN or infinite (corrupt input); score null, not averaged
};
const char* to_string(FrameStatus s);

/// A scored frame: per-cell values (row-major over the grid) and the frame score.
struct FrameScore {
  FrameStatus status = FrameStatus::no_returns;
  std::optional<double> score;  // null when no cell has a return
  GridShape grid;
  int cells_occupied = 0;
  std::vector<int32_t> n;               // valid pixels per cell
  std::vector<double> moran;            // NaN for an empty cell
  std::vector<double> multiplier;       // K per cell (1 for empty cells)
  std::vector<double> mean_intensity;   // NaN for an empty cell
};

/// Fills status, cells_occupied and score from the per-cell vectors, by the configured
/// empty-cell policy. Backends call this or reproduce it exactly on the device.
void finish_frame(FrameScore& frame, const MetricConfig& config);

}  // namespace lidarq
