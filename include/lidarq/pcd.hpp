#pragma once
// PCD (the Point Cloud Library's format), read and written without PCL.

#include <string>

#include "lidarq/io.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

enum class PcdEncoding { ascii, binary, binary_compressed };

/// Reads a PCD file, VERSION 0.5 to 0.7 (or none), DATA ascii, binary or binary_compressed.
/// Fields in any order and of any type (F 4/8, I and U 1/2/4/8); x, y, z required,
/// intensity (intensity_field_names()) and ring optional; of a COUNT > 1 field only the first
/// element is used; padding '_' and other fields are skipped. VIEWPOINT is ignored: points
/// stay in the frame the file has them in. Errors name the file and the header line or byte.
/// `intensity_field` names the field that fills intensity (--intensity-field); empty picks the
/// first of intensity_field_names() the file has. Without one the cloud's has_intensity_field
/// is false and its intensities 0.
Result<PointCloud> read_pcd(const std::string& path, const std::string& intensity_field);
Result<PointCloud> read_pcd(const std::string& path);
/// read_pcd into `out`, reusing its vectors and `buffers` (the file's bytes, the parsed
/// header, the decompressed data): a steady stream of PCD frames of any encoding reads with
/// no allocation. Same errors as read_pcd.
Status read_pcd_into(const std::string& path, const std::string& intensity_field,
                     PointCloud& out, ReadBuffers& buffers);

/// Writes x y z intensity as float32 (and ring as uint16 when the cloud has rings).
Status write_pcd(const std::string& path, const PointCloud& cloud,
                 PcdEncoding encoding = PcdEncoding::binary);

/// "ascii", "binary", "binary_compressed".
const char* to_string(PcdEncoding encoding);

}  // namespace lidarq
