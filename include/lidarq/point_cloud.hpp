#pragma once
// A LiDAR frame as the sensor delivered it: one entry per return, structure of arrays.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lidarq {

/// The points of one frame. x, y, z in metres in the sensor frame (x forward, z up);
/// intensity in the sensor's own scale. `ring` (beam index) and `label` (per-point class, e.g.
/// SemanticKITTI) are empty when the source has none, else the same length as x.
struct PointCloud {
  std::vector<float> x, y, z, intensity;
  std::vector<uint16_t> ring;
  std::vector<uint32_t> label;
  /// False when the file had no intensity field (an x-y-z PCD, PLY or CSV): the readers then
  /// fill intensity with 0, and the input checks (input_checks.hpp) say so instead of scoring
  /// the zeros as if the sensor had measured them.
  bool has_intensity_field = true;

  std::size_t size() const { return x.size(); }
  bool has_ring() const { return !ring.empty(); }
  bool has_labels() const { return !label.empty(); }

  /// Appends one point (ring and label only where the cloud carries them).
  void push_back(float px, float py, float pz, float pi) {
    x.push_back(px);
    y.push_back(py);
    z.push_back(pz);
    intensity.push_back(pi);
  }
  /// Removes every point (ring and label too), keeping the memory: a recycled frame's cloud.
  void clear() {
    x.clear();
    y.clear();
    z.clear();
    intensity.clear();
    ring.clear();
    label.clear();
    has_intensity_field = true;
  }
  void reserve(std::size_t n) {
    x.reserve(n);
    y.reserve(n);
    z.reserve(n);
    intensity.reserve(n);
  }
};

}  // namespace lidarq
