// Writes a PLY 1.0 vertex element, float x y z intensity [ushort ring], in any of the three
// encodings.

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/point_fields.hpp"
#include "io/scalar.hpp"
#include "lidarq/ply.hpp"

namespace lidarq {

Status write_ply(const std::string& path, const PointCloud& cloud, PlyEncoding encoding) {
  LIDARQ_TRY(io::check_writable(path, cloud));
  const std::size_t n = cloud.size();
  const bool ring = cloud.has_ring();
  std::string out = fmt::format(
      "ply\n"
      "format {} 1.0\n"
      "comment written by lidarq\n"
      "element vertex {}\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property float intensity\n"
      "{}"
      "end_header\n",
      to_string(encoding), n, ring ? "property ushort ring\n" : "");
  if (encoding == PlyEncoding::ascii) {
    for (std::size_t i = 0; i < n; ++i) io::append_text_point(out, cloud, i);
  } else {
    const bool swap = encoding == PlyEncoding::binary_big_endian;
    out.reserve(out.size() + n * (ring ? 18 : 16));
    for (std::size_t i = 0; i < n; ++i) io::append_binary_point(out, cloud, i, swap);
  }
  return io::write_file(path, out);
}

}  // namespace lidarq
