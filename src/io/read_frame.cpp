// The reader for a file, chosen by its extension (case-insensitive).

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"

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
  if (ends_with(path, ".bin")) {
    const bool nuscenes = options.pcd_bin_is_xyzir && ends_with(path, ".pcd.bin");
    return as_frame(read_bin(path, nuscenes ? BinFields::xyzir : options.bin_fields));
  }
  if (ends_with(path, ".csv") || ends_with(path, ".txt")) return as_frame(read_csv(path));
  if (ends_with(path, ".npy")) return as_frame(read_npy_range_image(path, options.image_geometry));
  if (ends_with(path, ".pcd")) return as_frame(read_pcd(path));
  if (ends_with(path, ".ply")) return as_frame(read_ply(path));
  const std::string ext = std::filesystem::path(path).extension().string();
  return fail(Errc::unsupported,
              path + ": unsupported file type " + (ext.empty() ? "(no extension)" : "'" + ext + "'") +
                  " (expected .bin, .pcd.bin, .csv, .txt, .npy, .pcd or .ply)");
}

}  // namespace lidarq
