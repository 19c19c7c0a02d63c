#pragma once
// PLY (the Stanford polygon format, as point clouds use it), read and written.

#include <string>

#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

enum class PlyEncoding { ascii, binary_little_endian, binary_big_endian };

/// Reads the `vertex` element of a PLY file (format ascii, binary_little_endian or
/// binary_big_endian 1.0). Properties of any scalar type, by either naming (char..double,
/// int8..float64); x, y, z required, intensity (intensity_field_names()) and ring optional, others
/// skipped, list properties included. Elements before `vertex` are skipped, those after it
/// (faces) not read. Errors name the file and the header line or byte.
/// `intensity_field` names the field that fills intensity (--intensity-field); empty picks the
/// first of intensity_field_names() the file has. Without one the cloud's has_intensity_field
/// is false and its intensities 0.
Result<PointCloud> read_ply(const std::string& path, const std::string& intensity_field);
Result<PointCloud> read_ply(const std::string& path);

/// Writes one `vertex` element: float x y z intensity (and ushort ring when the cloud has rings).
Status write_ply(const std::string& path, const PointCloud& cloud,
                 PlyEncoding encoding = PlyEncoding::binary_little_endian);

/// "ascii", "binary_little_endian", "binary_big_endian".
const char* to_string(PlyEncoding encoding);

}  // namespace lidarq
