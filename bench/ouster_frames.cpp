#include "ouster_frames.hpp"

#include <cmath>
#include <filesystem>
#include <numbers>
#include <variant>

#include "lidarq/frame_source.hpp"

namespace lidarq::bench {

std::vector<OusterFrame> ouster128_frames(const std::string& data_dir) {
  static constexpr std::pair<const char*, const char*> kCaptures[] = {
      {"os0-128", "OS-0-128-U1_v2.3.0_1024x10.pcap"},
      {"os1-128", "OS-1-128_v2.3.0_1024x10_lb_n3.pcap"},
      {"os2-128", "OS-2-128-U1_v2.3.0_1024x10.pcap"},
  };
  std::vector<OusterFrame> out;
  for (const auto& [model, name] : kCaptures) {
    const std::string path = data_dir + "/ouster_pcaps/" + name;
    if (!std::filesystem::exists(path)) continue;
    // The metadata JSON beside each capture gives its beam angles.
    auto source = open_frame_source(path, default_frame_setup());
    if (!source) continue;
    while (auto next = (*source)->next()) {
      if (!*next) continue;  // a frame the capture could not give: the others still count
      if (auto* image = std::get_if<RangeImage>(&(*next)->frame))
        out.push_back({model, std::move(*image)});
    }
  }
  return out;
}

PointCloud points_of(const RangeImage& image) {
  const ImageGeometry& g = image.geometry;
  constexpr double rad = std::numbers::pi / 180.0;
  PointCloud cloud;
  for (int u = 0; u < g.rows; ++u) {
    const double el = g.row_angle(u) * rad;
    for (int v = 0; v < g.cols; ++v) {
      const std::size_t p = static_cast<std::size_t>(u) * g.cols + v;
      const double r = image.range[p];
      if (!valid_range(image.range[p])) continue;
      const double az = g.col_angle(v) * rad;
      cloud.push_back(static_cast<float>(r * std::cos(el) * std::cos(az)),
                      static_cast<float>(r * std::cos(el) * std::sin(az)),
                      static_cast<float>(r * std::sin(el)), image.intensity[p]);
    }
  }
  return cloud;
}

}  // namespace lidarq::bench
