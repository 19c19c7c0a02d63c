#pragma once
// What PCD and PLY share between their fields and a PointCloud: which names fill which
// channel, filling a cloud from values of any type, and the checks on a cloud to be written.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "io/scalar.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq::io {

enum class Channel : uint8_t { none, x, y, z, intensity, ring };

/// The channel a field called `name` fills: x, y, z; intensity, reflectance or i; ring. Any
/// other name is read past (none).
Channel channel_of(std::string_view name);

/// Chooses the one field that fills intensity, before check_channels. `wanted` (--intensity-field)
/// names it exactly (an error listing the fields when there is none); empty picks the first of
/// intensity_field_names() the file has, case-insensitively, so a file with both `intensity`
/// and `reflectivity` (Ouster) is read rather than refused. Every other field is read past.
Status pick_intensity(std::vector<Channel>& channels, const std::vector<std::string>& names,
                      const std::string& wanted);

/// Checks the channels of a file's fields, in field order (`names` their names): x, y and z
/// present, no channel given twice. The message names the field, without a location.
Status check_channels(const std::vector<Channel>& channels, const std::vector<std::string>& names);

/// A cloud of n points filled value by value. Intensity is 0 where the file has none, so the
/// cloud keeps PointCloud's invariant of one intensity per point.
class CloudFiller {
 public:
  /// `has_intensity` false: the file has no intensity field (the cloud says so, values 0).
  CloudFiller(std::size_t n, bool has_ring, bool has_intensity = true);
  /// The same, filling `reuse`'s vectors (resized, their storage kept; labels cleared).
  CloudFiller(PointCloud&& reuse, std::size_t n, bool has_ring, bool has_intensity);

  /// Stores the value at p (a field of type t) as point i's channel c.
  Status put(Channel c, std::size_t i, const char* p, Scalar t, bool swap) {
    if (c == Channel::ring) return put_ring(i, load_double(p, t, swap));
    put_float(c, i, load_float(p, t, swap));
    return {};
  }
  /// Stores a value read from text; `token` is known to be a number.
  Status put_text(Channel c, std::size_t i, std::string_view token, double value);

  PointCloud take() { return std::move(cloud_); }

 private:
  void put_float(Channel c, std::size_t i, float v);
  Status put_ring(std::size_t i, double v);

  PointCloud cloud_;
};

/// Checks that a cloud can be written: every channel as long as x (intensity may be empty,
/// written as 0).
Status check_writable(const std::string& path, const PointCloud& cloud);

/// Point i's intensity, 0 for a cloud without intensities.
inline float intensity_or_zero(const PointCloud& cloud, std::size_t i) {
  return cloud.intensity.empty() ? 0.0f : cloud.intensity[i];
}

/// Appends point i as text, "x y z intensity[ ring]\n", floats with round-trip precision.
void append_text_point(std::string& out, const PointCloud& cloud, std::size_t i);
/// Appends point i as float32 x y z intensity [uint16 ring], byte-swapped when `swap`.
void append_binary_point(std::string& out, const PointCloud& cloud, std::size_t i, bool swap);

}  // namespace lidarq::io
