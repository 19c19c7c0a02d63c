#include "lidarq/frame_reader.hpp"

#include <optional>
#include <utility>
#include <variant>

#include "lidarq/input_checks.hpp"
#include "lidarq/labels.hpp"

namespace lidarq {

FrameReader::FrameReader(const FrameSetup& setup, int threads)
    : setup_(setup), read_(setup.read), projector_(threads) {
  read_.image_geometry.row_elevation_deg.clear();
}

Status FrameReader::load(const std::string& path, SetupFrame& out) {
  if (auto ok = read_frame_into(path, read_, frame_, buffers_); !ok) return ok;
  if (auto* image = std::get_if<RangeImage>(&frame_)) {
    if (setup_.labels)
      return fail(Errc::invalid_argument,
                  path + ": labels: a .npy range image has no points to label");
    // The beam table applies only to an image with as many rows (read_frame(path, setup)).
    const auto& table = setup_.geometry.row_elevation_deg;
    if (!table.empty() && static_cast<std::size_t>(image->geometry.rows) == table.size())
      image->geometry.row_elevation_deg = table;
    if (auto ok = take_image(*image, out); !ok) return ok.error().with_context(path);
    return {};
  }
  auto& cloud = std::get<PointCloud>(frame_);
  // As frame_image does: into the sensor's frame first, then the intensity check, the
  // projection and the input checks on the moved points.
  if (setup_.extrinsic) move_to_sensor_frame(cloud, *setup_.extrinsic);
  if (auto ok = check_intensity(cloud, setup_); !ok) return ok.error().with_context(path);
  if (setup_.labels)
    if (auto ok = attach_labels(cloud, label_path_for(path)); !ok)
      return ok.error().with_context(path);
  if (keep_points_ && !setup_.rings) {
    if (auto ok = validate(setup_.metric, setup_.geometry); !ok)
      return ok.error().with_context(path);
    out.projected = true;
    out.stats = {};
    out.warnings.clear();
    out.cloud = cloud;  // assigned, not made: the vectors of a recycled frame are reused
    return {};
  }
  if (auto ok = project(cloud, out); !ok) return ok.error().with_context(path);
  if (setup_.labels) out.cloud = cloud;
  else out.cloud.reset();
  return {};
}

Status FrameReader::image_of(const PointCloud& data_cloud, SetupFrame& out) {
  if (setup_.extrinsic) {
    moved_ = data_cloud;  // into the memory of the last frame's
    move_to_sensor_frame(moved_, *setup_.extrinsic);
  }
  const PointCloud& cloud = setup_.extrinsic ? moved_ : data_cloud;
  LIDARQ_TRY(check_intensity(cloud, setup_));
  LIDARQ_TRY(project(cloud, out));
  out.cloud.reset();
  return {};
}

Status FrameReader::image_of(RangeImage& image, SetupFrame& out) { return take_image(image, out); }

Status FrameReader::take_image(RangeImage& image, SetupFrame& out) {
  LIDARQ_TRY(validate(setup_.metric, image.geometry));
  // Swapped, not moved: the caller's old image becomes the next frame's buffer.
  std::swap(out.image, image);
  out.projected = false;
  uint64_t filled = 0;
  for (float r : out.image.range) filled += r > 0;
  out.stats = {};
  out.stats.points_in = out.stats.points_used = out.stats.pixels_filled = filled;
  out.cloud.reset();
  out.warnings.clear();
  return {};
}

Status FrameReader::project(const PointCloud& cloud, SetupFrame& out) {
  const RingMapping* rings = setup_.rings ? &*setup_.rings : nullptr;
  LIDARQ_TRY(projector_.project(cloud, setup_.geometry, rings, out.image, &out.stats));
  LIDARQ_TRY(validate(setup_.metric, out.image.geometry));
  out.projected = true;
  const PointLanding landing = projector_.last_landing();
  out.warnings = check_cloud(cloud, setup_, out.stats, &landing);
  return {};
}

}  // namespace lidarq
