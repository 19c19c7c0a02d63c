// Writes PCD v0.7 with fields x y z intensity (float32) [ring (uint16)], HEIGHT 1, in any of
// the three encodings, readable by PCL and by read_pcd.

#include <lzf.h>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/point_fields.hpp"
#include "io/scalar.hpp"
#include "lidarq/pcd.hpp"

namespace lidarq {

namespace {

// One field's values for every point, as the file stores them.
void append_field(std::string& out, const PointCloud& cloud, int field) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    switch (field) {
      case 0: io::store(out, cloud.x[i], false); break;
      case 1: io::store(out, cloud.y[i], false); break;
      case 2: io::store(out, cloud.z[i], false); break;
      case 3: io::store(out, io::intensity_or_zero(cloud, i), false); break;
      default: io::store(out, cloud.ring[i], false); break;
    }
  }
}

}  // namespace

Status write_pcd(const std::string& path, const PointCloud& cloud, PcdEncoding encoding) {
  LIDARQ_TRY(io::check_writable(path, cloud));
  const std::size_t n = cloud.size();
  const bool ring = cloud.has_ring();
  const int fields = ring ? 5 : 4;
  std::string out = fmt::format(
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\n"
      "FIELDS x y z intensity{}\n"
      "SIZE 4 4 4 4{}\n"
      "TYPE F F F F{}\n"
      "COUNT 1 1 1 1{}\n"
      "WIDTH {}\n"
      "HEIGHT 1\n"
      "VIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS {}\n"
      "DATA {}\n",
      ring ? " ring" : "", ring ? " 2" : "", ring ? " U" : "", ring ? " 1" : "", n, n,
      to_string(encoding));

  switch (encoding) {
    case PcdEncoding::ascii:
      for (std::size_t i = 0; i < n; ++i) io::append_text_point(out, cloud, i);
      break;
    case PcdEncoding::binary:
      out.reserve(out.size() + n * (ring ? 18 : 16));
      for (std::size_t i = 0; i < n; ++i) io::append_binary_point(out, cloud, i, false);
      break;
    case PcdEncoding::binary_compressed: {
      std::string raw;
      raw.reserve(n * (ring ? 18 : 16));
      for (int f = 0; f < fields; ++f) append_field(raw, cloud, f);
      if (raw.size() > 0xFFFFFFFFu)
        return fail(Errc::invalid_argument,
                    fmt::format("{}: {} bytes is too much for binary_compressed", path, raw.size()));
      // LZF can expand incompressible data by about 1/32; this much room always suffices.
      std::string packed(raw.size() + raw.size() / 16 + 64, '\0');
      unsigned size = 0;
      if (!raw.empty()) {
        size = lzf_compress(raw.data(), static_cast<unsigned>(raw.size()), packed.data(),
                            static_cast<unsigned>(packed.size()));
        if (size == 0)
          return fail(Errc::internal, fmt::format("{}: LZF compression failed", path));
      }
      io::store(out, static_cast<uint32_t>(size), false);
      io::store(out, static_cast<uint32_t>(raw.size()), false);
      out.append(packed.data(), size);
      break;
    }
  }
  return io::write_file(path, out);
}

}  // namespace lidarq
