// Headerless little-endian float32 records (KITTI .bin, nuScenes .pcd.bin), and the writer the
// tests make fixtures with.

#include <bit>
#include <cstring>
#include <vector>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/scalar.hpp"
#include "lidarq/io.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

static_assert(std::endian::native == std::endian::little,
              ".bin files are little-endian; this reader copies them as they are");

namespace {

std::size_t floats_per_record(BinFields fields) { return fields == BinFields::xyzir ? 5 : 4; }

const char* record_layout(BinFields fields) {
  return fields == BinFields::xyzir ? "x y z intensity ring" : "x y z intensity";
}

}  // namespace

const char* to_string(BinFields fields) { return fields == BinFields::xyzir ? "xyzir" : "xyzi"; }

std::optional<BinFields> parse_bin_fields(const std::string& s) {
  if (s == "xyzi") return BinFields::xyzi;
  if (s == "xyzir") return BinFields::xyzir;
  return std::nullopt;
}

namespace {

// The records of `bytes` into `cloud`, its vectors resized (not reallocated once large enough).
Status read_bin_records(std::string_view bytes, const std::string& file_path, BinFields fields,
                        PointCloud& cloud) {
  // The path as every message shows it; built only for a message.
  auto path = [&] { return quote_bytes(file_path); };
  const std::size_t per = floats_per_record(fields);
  const std::size_t record = per * sizeof(float);
  if (bytes.size() % record != 0)
    return fail(Errc::parse,
                fmt::format("{}: size {} bytes is not a multiple of the {}-byte record ({})", path(),
                            bytes.size(), record, record_layout(fields)));
  const std::size_t n = bytes.size() / record;
  // Values are loaded from the file's bytes in place, not from a float copy of them: peak
  // memory is the file plus the cloud (2x the file), not 3x.
  const char* data = bytes.data();
  auto value = [&](std::size_t i, std::size_t k) {
    return io::detail::load_raw<float>(data + (i * per + k) * sizeof(float), false);
  };

  cloud.x.resize(n);
  cloud.y.resize(n);
  cloud.z.resize(n);
  cloud.intensity.resize(n);
  cloud.ring.resize(fields == BinFields::xyzir ? n : 0);
  cloud.label.clear();
  // NaN or infinite coordinates are kept: projection drops and counts them as invalid.
  if (fields != BinFields::xyzir) {
    // Plain pointers, and a copy of the bytes to a local record: stores through the vectors'
    // own pointers, which the file's bytes (char) may alias for the compiler, made it reload
    // them for every value (this loop was ~5 % of a scan).
    float* const x = cloud.x.data();
    float* const y = cloud.y.data();
    float* const z = cloud.z.data();
    float* const g = cloud.intensity.data();
    std::size_t i = 0;
#if defined(__AVX2__)
    // 8 records at a time: four loads of two records, a 4x4 transpose in each 128-bit half,
    // and a permutation from the halves' (0 2 4 6 | 1 3 5 7) to 0..7. About half the
    // instructions of the loop below, which was most of a KITTI file's reading after the
    // kernel's copy.
    const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
    for (; i + 8 <= n; i += 8) {
      const char* r = data + i * record;
      const __m256 p01 = _mm256_loadu_ps(reinterpret_cast<const float*>(r));
      const __m256 p23 = _mm256_loadu_ps(reinterpret_cast<const float*>(r + 32));
      const __m256 p45 = _mm256_loadu_ps(reinterpret_cast<const float*>(r + 64));
      const __m256 p67 = _mm256_loadu_ps(reinterpret_cast<const float*>(r + 96));
      const __m256 t0 = _mm256_unpacklo_ps(p01, p23), t1 = _mm256_unpackhi_ps(p01, p23);
      const __m256 t2 = _mm256_unpacklo_ps(p45, p67), t3 = _mm256_unpackhi_ps(p45, p67);
      _mm256_storeu_ps(x + i, _mm256_permutevar8x32_ps(_mm256_shuffle_ps(t0, t2, 0x44), order));
      _mm256_storeu_ps(y + i, _mm256_permutevar8x32_ps(_mm256_shuffle_ps(t0, t2, 0xEE), order));
      _mm256_storeu_ps(z + i, _mm256_permutevar8x32_ps(_mm256_shuffle_ps(t1, t3, 0x44), order));
      _mm256_storeu_ps(g + i, _mm256_permutevar8x32_ps(_mm256_shuffle_ps(t1, t3, 0xEE), order));
    }
#endif
    for (; i < n; ++i) {
      float v[4];
      std::memcpy(v, data + i * record, sizeof v);
      x[i] = v[0];
      y[i] = v[1];
      z[i] = v[2];
      g[i] = v[3];
    }
    return {};
  }
  for (std::size_t i = 0; i < n; ++i) {
    cloud.x[i] = value(i, 0);
    cloud.y[i] = value(i, 1);
    cloud.z[i] = value(i, 2);
    cloud.intensity[i] = value(i, 3);
    if (fields == BinFields::xyzir) {
      auto ring = io::ring_from_number(value(i, 4));
      if (!ring) return ring.error().with_context(fmt::format("{}: point {}", path(), i));
      cloud.ring[i] = *ring;
    }
  }
  return {};
}

}  // namespace

Result<PointCloud> read_bin(const std::string& file_path, BinFields fields) {
  auto bytes = io::read_file(file_path);
  if (!bytes) return bytes.error();
  PointCloud cloud;
  LIDARQ_TRY(read_bin_records(*bytes, file_path, fields, cloud));
  return cloud;
}

Status read_bin_into(const std::string& file_path, BinFields fields, PointCloud& out,
                     ReadBuffers& buffers) {
  auto bytes = io::read_file_into(file_path, buffers.impl().bytes);
  if (!bytes) return bytes.error();
  return read_bin_records(*bytes, file_path, fields, out);
}

Status write_bin(const std::string& path, const PointCloud& cloud, BinFields fields) {
  const std::size_t n = cloud.size();
  if (fields == BinFields::xyzir && cloud.ring.size() != n)
    return fail(Errc::invalid_argument, path + ": xyzir needs a ring for every point");
  const std::size_t per = floats_per_record(fields);
  std::vector<float> values;
  values.reserve(n * per);
  for (std::size_t i = 0; i < n; ++i) {
    values.insert(values.end(), {cloud.x[i], cloud.y[i], cloud.z[i], cloud.intensity[i]});
    if (fields == BinFields::xyzir) values.push_back(static_cast<float>(cloud.ring[i]));
  }
  return io::write_file(path, {reinterpret_cast<const char*>(values.data()),
                               values.size() * sizeof(float)});
}

}  // namespace lidarq
