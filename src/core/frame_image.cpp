// A frame under a setup: the one way any entry point turns points (or a .npy image) into the
// range image it scores, with the check that the setup's cells divide it.

#include <algorithm>
#include <filesystem>
#include <variant>

#include "lidarq/frame_setup.hpp"
#include "lidarq/input_checks.hpp"
#include "lidarq/labels.hpp"

namespace lidarq {

namespace fs = std::filesystem;

namespace {

uint64_t pixels_with_returns(const RangeImage& image) {
  return static_cast<uint64_t>(
      std::count_if(image.range.begin(), image.range.end(), [](float r) { return r > 0; }));
}

}  // namespace

Result<SetupFrame> frame_image(const PointCloud& data_cloud, const FrameSetup& setup) {
  std::optional<PointCloud> moved;
  if (setup.extrinsic) moved = to_sensor_frame(data_cloud, *setup.extrinsic);
  const PointCloud& cloud = moved ? *moved : data_cloud;
  LIDARQ_TRY(check_intensity(cloud, setup));
  SetupFrame out;
  auto projected = setup.rings ? project(cloud, setup.geometry, *setup.rings, &out.stats)
                               : project(cloud, setup.geometry, &out.stats);
  if (!projected) return projected.error();
  out.image = std::move(projected).value();
  LIDARQ_TRY(validate(setup.metric, out.image.geometry));
  out.warnings = check_cloud(cloud, setup, out.stats);
  return out;
}

Result<SetupFrame> frame_points(PointCloud cloud, const FrameSetup& setup) {
  if (setup.rings)
    return fail(Errc::invalid_argument, "rows from rings are projected on the host only");
  if (setup.extrinsic) cloud = to_sensor_frame(cloud, *setup.extrinsic);
  LIDARQ_TRY(check_intensity(cloud, setup));
  LIDARQ_TRY(validate(setup.metric, setup.geometry));
  SetupFrame out;
  out.cloud = std::move(cloud);
  return out;
}

Result<SetupFrame> frame_image(RangeImage image, const FrameSetup& setup) {
  LIDARQ_TRY(validate(setup.metric, image.geometry));
  SetupFrame out;
  out.image = std::move(image);
  out.projected = false;
  out.stats.points_in = out.stats.points_used = out.stats.pixels_filled =
      pixels_with_returns(out.image);
  return out;
}

Result<Frame> read_frame(const std::string& path, const FrameSetup& setup) {
  // A .npy image's rows come from the array: the beam table applies only to as many rows.
  ReadOptions read = setup.read;
  const std::vector<double>& table = setup.geometry.row_elevation_deg;
  read.image_geometry.row_elevation_deg.clear();
  auto frame = read_frame(path, read);
  if (!frame) return frame;
  if (auto* image = std::get_if<RangeImage>(&frame.value()))
    if (!table.empty() && static_cast<std::size_t>(image->geometry.rows) == table.size())
      image->geometry.row_elevation_deg = table;
  return frame;
}

Result<SetupFrame> load_frame(const std::string& path, const FrameSetup& setup) {
  auto frame = read_frame(path, setup);
  if (!frame) return frame.error();
  if (auto* image = std::get_if<RangeImage>(&frame.value())) {
    if (setup.labels)
      return fail(Errc::invalid_argument,
                  path + ": labels: a .npy range image has no points to label");
    auto out = frame_image(std::move(*image), setup);
    if (!out) return out.error().with_context(path);
    return out;
  }
  auto& cloud = std::get<PointCloud>(frame.value());
  if (setup.labels)
    if (auto ok = attach_labels(cloud, label_path_for(path)); !ok)
      return ok.error().with_context(path);
  auto out = frame_image(cloud, setup);
  if (!out) return out.error().with_context(path);
  if (setup.labels) out->cloud = std::move(cloud);
  return out;
}

std::string label_path_for(const std::string& path) {
  const fs::path p(path);
  fs::path stem = p.filename();
  stem.replace_extension(".label");
  const fs::path beside = p.parent_path() / stem;
  const fs::path kitti = p.parent_path().parent_path() / "labels" / stem;
  std::error_code ec;
  if (!fs::exists(beside, ec) && fs::exists(kitti, ec)) return kitti.string();
  return beside.string();
}

}  // namespace lidarq
