#pragma once
// Caller-owned rows of float32 fields (lidarq/point_rows.hpp) seen as the PointCloud that the
// projection's definition (core/project_points.hpp) and the input checks (input_checks.cpp)
// read: only the element access differs, so both give what they give for a PointCloud.

#include <cstddef>

#include "lidarq/point_rows.hpp"

namespace lidarq::detail {

/// One field of every row, indexable like a PointCloud's vector.
struct Column {
  const float* first = nullptr;
  std::size_t stride = 0;
  std::size_t count = 0;
  float operator[](std::size_t i) const { return first[i * stride]; }
  std::size_t size() const { return count; }
};

/// The rows as a PointCloud: x, y, z, intensity, and the ring (the 5th field) when there is one.
struct RowsCloud {
  Column x, y, z, intensity, ring;
  bool has_intensity_field = true;  // an array always has the column
  std::size_t size() const { return x.count; }
  bool has_ring() const { return ring.count > 0; }
};

inline RowsCloud columns(const PointRows& p) {
  auto column = [&](std::size_t field) { return Column{p.data + field, p.stride, p.count}; };
  return {column(0), column(1), column(2), column(3),
          p.has_ring() ? column(4) : Column{nullptr, p.stride, 0}};
}

}  // namespace lidarq::detail
