#pragma once
// The input checks' per-point work (lidarq/input_checks.hpp, measure_beams): which row of the
// grid an elevation falls in (its nearest beam, by the definition or by a table that gives the
// same answer), and the sort of one row's points by azimuth.

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "lidarq/geometry.hpp"

namespace lidarq::detail {

/// The row of elevation `el` in degrees: its nearest beam of the geometry's table (the lower
/// one at a tie), or its uniform row; -1 outside the field of view. The definition.
int row_of_elevation_deg(double el, const ImageGeometry& g);

/// row_of_elevation_deg for a stream of points without its binary search per point: a table
/// of narrow bins of elevation, each holding the row of every elevation in it, or -1 for a
/// bin that a decision edge (halfway between two beams) crosses, where the definition
/// decides. The definition is monotonic in the elevation, so a bin whose two ends (widened by
/// far more than the bin index's rounding) get one row holds only that row.
class RowLookup {
 public:
  /// Makes the table of `g`, again only when the geometry changed.
  void prepare(const ImageGeometry& g);
  /// row_of_elevation_deg(el, g) for the prepared geometry; `el` must not be NaN.
  int row(double el) const {
    if (el > g_.el_max_deg || el < g_.el_min_deg) return -1;
    if (bins_.empty()) return row_of_elevation_deg(el, g_);
    const double at = (el - g_.el_min_deg) * scale_;
    const int r = bins_[static_cast<std::size_t>(at < last_ ? at : last_)];
    return r >= 0 ? r : row_of_elevation_deg(el, g_);
  }
  /// Bins a decision edge crosses (their points take the definition's path).
  std::size_t edge_bins() const;

 private:
  ImageGeometry g_;
  bool ready_ = false;
  double scale_ = 0, last_ = 0;
  std::vector<int16_t> bins_;
};

/// Sorts one row's (azimuth, elevation) points, azimuths in [-180, 180] degrees, into the
/// order std::sort gives. A row in scan order (a seam, a few points out of place: a few
/// ascending runs) is sorted by merging its runs; any other is placed by azimuth
/// bucket (a counting sort; the bucket is monotonic in the azimuth), then an insertion sort
/// orders the few points that share a bucket. Linear,
/// where a comparison sort of each measured row was a tenth of a scan's time; a row with more
/// than 32 points in one bucket (one azimuth: a sensor at standstill) gets std::sort. The vectors are
/// scratch, kept by the caller so that a stream of frames allocates nothing.
void sort_row(std::pair<float, float>* first, std::pair<float, float>* last,
              std::vector<std::pair<float, float>>& scratch, std::vector<uint32_t>& count);

/// The element of rank v.size() / 2 (what std::nth_element puts there), for floats that are
/// all >= 0 and not NaN, whose bit patterns sort as the floats do: a radix select (three
/// counting passes over fewer and fewer elements) instead of a comparison one, which was a
/// tenth of a scan. 0 for an empty vector. `v` is scratch: its order is lost.
float median_of_nonnegative(std::vector<float>& v);

/// How many of this thread's measure_beams calls with a landing took the one-pass path: the
/// thread's last landed frame measured the same rows, and its points fitted the room kept for
/// them (src/core/input_checks.cpp, MeasuredRowGuess). For tests.
uint64_t measured_row_guesses_taken();

}  // namespace lidarq::detail
