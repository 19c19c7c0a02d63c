#pragma once
// Reading frames from files. One reader per format in src/io/; read_frame picks by extension.

#include <string>
#include <variant>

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
  /// Geometry given to `.npy` range images: their rows and cols come from the array, the
  /// angles from here.
  ImageGeometry image_geometry;
};

/// A frame as read: points, or an already projected range image (.npy).
using Frame = std::variant<PointCloud, RangeImage>;

/// Reads KITTI-style float32 records (4 or 5 floats per point).
Result<PointCloud> read_bin(const std::string& path, BinFields fields);
/// Reads `x,y,z,intensity[,ring]` text lines (comma or whitespace separated, '#' comments).
Result<PointCloud> read_csv(const std::string& path);
/// Reads a NumPy (M, N, 2) float32/float64 array of (range, intensity).
Result<RangeImage> read_npy_range_image(const std::string& path, const ImageGeometry& angles);

/// Reads any supported file, chosen by extension (.bin, .csv, .txt, .npy).
Result<Frame> read_frame(const std::string& path, const ReadOptions& options = {});

}  // namespace lidarq
