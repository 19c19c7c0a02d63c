// The reader for a file, chosen by its extension (case-insensitive).

#include <algorithm>
#include <cctype>
#include <filesystem>

#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

namespace {

bool ends_with(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         std::equal(suffix.rbegin(), suffix.rend(), s.rbegin(), [](char a, char b) {
           return a == std::tolower(static_cast<unsigned char>(b));
         });
}

template <class T>
Result<Frame> as_frame(Result<T> r) {
  if (!r) return r.error();
  return Frame(std::move(r).value());
}

}  // namespace

Result<Frame> read_frame(const std::string& path, const ReadOptions& options) {
  // A missing path or a directory is that, not a file of an unsupported type.
  LIDARQ_TRY(io::check_file_path(path));
  if (ends_with(path, ".bin")) {
    const bool nuscenes = options.pcd_bin_is_xyzir && ends_with(path, ".pcd.bin");
    return as_frame(read_bin(path, nuscenes ? BinFields::xyzir : options.bin_fields));
  }
  if (ends_with(path, ".csv") || ends_with(path, ".txt")) return as_frame(read_csv(path));
  if (ends_with(path, ".npy")) return as_frame(read_npy_range_image(path, options.image_geometry));
  if (ends_with(path, ".pcd")) return as_frame(read_pcd(path, options.intensity_field));
  if (ends_with(path, ".ply")) return as_frame(read_ply(path, options.intensity_field));
  const std::string ext = std::filesystem::path(path).extension().string();
  return fail(Errc::unsupported,
              fmt::format("{}: unsupported file type {} (expected .bin, .pcd.bin, .csv, .txt, "
                          ".npy, .pcd or .ply)",
                          quote_bytes(path),
                          ext.empty() ? std::string("(no extension)")
                                      : fmt::format("'{}'", quote_bytes(ext))));
}

Status read_frame_into(const std::string& path, const ReadOptions& options, Frame& out,
                       ReadBuffers& buffers) {
  if (ends_with(path, ".bin")) {
    const bool nuscenes = options.pcd_bin_is_xyzir && ends_with(path, ".pcd.bin");
    if (!std::holds_alternative<PointCloud>(out)) out.emplace<PointCloud>();
    return read_bin_into(path, nuscenes ? BinFields::xyzir : options.bin_fields,
                         std::get<PointCloud>(out), buffers);
  }
  if (ends_with(path, ".npy")) {
    if (!std::holds_alternative<RangeImage>(out)) out.emplace<RangeImage>();
    return read_npy_into(path, options.image_geometry, std::get<RangeImage>(out), buffers);
  }
  if (ends_with(path, ".pcd")) {
    if (!std::holds_alternative<PointCloud>(out)) out.emplace<PointCloud>();
    return read_pcd_into(path, options.intensity_field, std::get<PointCloud>(out), buffers);
  }
  auto frame = read_frame(path, options);
  if (!frame) return frame.error();
  out = std::move(frame).value();
  return {};
}

}  // namespace lidarq
