#pragma once
// Reading frames from files. One reader per format in src/io/; read_frame picks by extension.

#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "lidarq/point_cloud.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// Record layout of headerless float32 `.bin` files.
enum class BinFields {
  xyzi,   // KITTI: x y z intensity
  xyzir,  // nuScenes .pcd.bin and others: x y z intensity ring
};

struct ReadOptions {
  BinFields bin_fields = BinFields::xyzi;
  /// When true, names ending `.pcd.bin` are read as xyzir whatever bin_fields says: nuScenes
  /// writes 5 floats, and 20-byte records read as 16-byte ones would pass the size check for
  /// 4 in 5 files and give garbage points. The CLI clears it when --fields is given.
  bool pcd_bin_is_xyzir = true;
  /// The PCD/PLY field read as intensity (--intensity-field); empty: the first of
  /// intensity_field_names() the file has.
  std::string intensity_field;
  /// Geometry given to `.npy` range images: their rows and cols come from the array, the
  /// angles from here.
  ImageGeometry image_geometry;
};

/// A frame as read: points, or an already projected range image (.npy).
using Frame = std::variant<PointCloud, RangeImage>;

/// The field names read as intensity when --intensity-field names none, in order of preference
/// (matched case-insensitively): intensity, reflectance, reflectivity, remission,
/// scalar_Intensity (CloudCompare), signal (Ouster), i.
const std::vector<std::string>& intensity_field_names();

/// Reads KITTI-style float32 records (4 or 5 floats per point).
Result<PointCloud> read_bin(const std::string& path, BinFields fields);
/// Reads `x,y,z[,intensity[,ring]]` text lines (3 numbers: no intensity field, 0 filled) (comma or whitespace separated, '#' comments).
Result<PointCloud> read_csv(const std::string& path);
/// Reads a NumPy (M, N, 2) float32/float64 array of (range, intensity).
Result<RangeImage> read_npy_range_image(const std::string& path, const ImageGeometry& angles);

/// Reads any supported file, chosen by extension (.bin, .csv, .txt, .npy, .pcd, .ply).
Result<Frame> read_frame(const std::string& path, const ReadOptions& options = {});

/// What the readers keep between frames (the file's bytes), so that reading a stream of
/// similar frames into the same Frame allocates nothing once warm.
class ReadBuffers {
 public:
  ReadBuffers();
  ~ReadBuffers();
  ReadBuffers(const ReadBuffers&) = delete;
  ReadBuffers& operator=(const ReadBuffers&) = delete;

  struct Impl;  // src/io/file_bytes.hpp
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// read_frame into `out`, reusing its vectors and `buffers`: .bin, .npy and .pcd frames read
/// with no allocation and no zero-fill (the vectors only grow, and only the growth is
/// zeroed); other formats are read as read_frame reads them. Same errors as read_frame.
Status read_frame_into(const std::string& path, const ReadOptions& options, Frame& out,
                       ReadBuffers& buffers);
/// read_bin into `out` (its vectors reused; ring cleared for xyzi, label cleared).
Status read_bin_into(const std::string& path, BinFields fields, PointCloud& out,
                     ReadBuffers& buffers);
/// read_npy_range_image into `out` (its vectors reused).
Status read_npy_into(const std::string& path, const ImageGeometry& angles, RangeImage& out,
                     ReadBuffers& buffers);

/// The name of a record layout as --fields spells it ("xyzi", "xyzir").
const char* to_string(BinFields fields);
/// Parses a --fields value; nullopt for an unknown name.
std::optional<BinFields> parse_bin_fields(const std::string& s);

// Writers, for test fixtures and tools that convert frames. Each writes the format its reader
// reads, so that write then read gives back the same values.

/// Writes float32 records; xyzir needs a cloud with a ring per point.
Status write_bin(const std::string& path, const PointCloud& cloud, BinFields fields);
/// Writes one `x,y,z,intensity[,ring]` line per point, floats with round-trip precision.
Status write_csv(const std::string& path, const PointCloud& cloud);

enum class NpyDtype { float32, float64 };
/// Writes an image as a NumPy v1.0 (rows, cols, 2) array of (range, intensity), C order.
Status write_npy(const std::string& path, const RangeImage& image,
                 NpyDtype dtype = NpyDtype::float32);

}  // namespace lidarq
