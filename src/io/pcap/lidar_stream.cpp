// The shared parts of the packet streams, and a decoded frame as a SourceFrame.

#include <algorithm>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "io/json_text.hpp"
#include "io/pcap/lidar_stream.hpp"
#include "io/pcap/stream_support.hpp"

namespace lidarq {

std::optional<ReturnChoice> parse_return_choice(const std::string& s) {
  if (s == "strongest") return ReturnChoice::strongest;
  if (s == "last") return ReturnChoice::last;
  if (s == "nearest") return ReturnChoice::nearest;
  return std::nullopt;
}

}  // namespace lidarq

namespace lidarq::pcap {

ImageGeometry geometry_from_elevations(std::span<const double> el, int cols,
                                       std::vector<int>* row_of_beam) {
  std::vector<int> order(el.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return el[a] > el[b]; });
  ImageGeometry g;
  g.rows = static_cast<int>(el.size());
  g.cols = cols;
  g.az_min_deg = -180.0;
  g.az_max_deg = 180.0;
  g.row_elevation_deg.resize(el.size());
  if (row_of_beam) row_of_beam->assign(el.size(), 0);
  for (std::size_t r = 0; r < order.size(); ++r) {
    g.row_elevation_deg[r] = el[order[r]];
    if (row_of_beam) (*row_of_beam)[order[r]] = static_cast<int>(r);
  }
  // The field of view reaches half a beam spacing past the outer beams.
  const auto& t = g.row_elevation_deg;
  const double top_gap = t.size() > 1 ? t[0] - t[1] : 1.0;
  const double bottom_gap = t.size() > 1 ? t[t.size() - 2] - t.back() : 1.0;
  g.el_max_deg = std::min(90.0, t.empty() ? 1.0 : t[0] + top_gap / 2);
  g.el_min_deg = std::max(-90.0, t.empty() ? -1.0 : t.back() - bottom_gap / 2);
  return g;
}

double time_past_hour(double past_hour, double near) {
  const double hour = std::floor(near / 3600.0) * 3600.0;
  double t = hour + past_hour;
  if (t - near > 1800.0) t -= 3600.0;
  if (near - t > 1800.0) t += 3600.0;
  return t;
}

void add_completeness_warnings(CaptureFrame& f) {
  const Completeness& c = f.completeness;
  if (!c.partial.empty()) {
    f.warnings.push_back({"partial_rotation",
                          fmt::format("the {} rotation of the capture is partial: {} of {} columns",
                                      c.partial, c.columns_present, c.columns_expected)});
  } else if (c.columns_present < c.columns_expected) {
    f.warnings.push_back({"missing_columns", fmt::format("{} of {} columns present",
                                                         c.columns_present, c.columns_expected)});
  }
  if (c.missing_packets > 0)
    f.warnings.push_back({"missing_packets",
                          fmt::format("{} packets missing inside the frame", c.missing_packets)});
  if (c.out_of_order > 0)
    f.warnings.push_back({"out_of_order_packets",
                          fmt::format("{} packets arrived out of order", c.out_of_order)});
  if (c.duplicate > 0)
    f.warnings.push_back({"duplicate_packets",
                          fmt::format("{} duplicate packets skipped", c.duplicate)});
}

std::optional<FrameWarning> single_return_warning(ReturnChoice choice, bool dual,
                                                  const std::string& mode) {
  if (dual || choice == ReturnChoice::strongest) return std::nullopt;
  return FrameWarning{"single_return",
                      fmt::format("--return {}: the stream has one return per pixel ({}), so "
                                  "there is none to choose",
                                  choice == ReturnChoice::last ? "last" : "nearest", mode)};
}

CaptureFrame LidarStream::new_frame_of(const ImageGeometry& g) {
  CaptureFrame f;
  if (!spare_.empty()) {
    f = std::move(spare_.back());
    spare_.pop_back();
  }
  f.image.reset(g);
  f.timestamp = 0.0;
  f.completeness = {};
  f.warnings.clear();
  f.intensity_field.clear();
  return f;
}

void take_source_frame(CaptureFrame& frame, int64_t index, const SensorIdentity& sensor,
                       SourceFrame& out) {
  // The members in the order the records have always listed them.
  std::string& s = out.record_fields;
  s.clear();
  auto add = [&s](auto&&... parts) { (s.append(parts), ...); };
  auto add_number = [&s](auto v) { fmt::format_to(std::back_inserter(s), "{}", v); };
  add("{\"sensor\":{\"vendor\":");
  io::append_json_string(s, sensor.vendor);
  add(",\"model\":");
  io::append_json_string(s, sensor.model);
  add(",\"serial\":");
  if (sensor.serial.empty()) add("null");
  else io::append_json_string(s, sensor.serial);
  add("}");
  if (!frame.intensity_field.empty()) {
    add(",\"intensity_field\":");
    io::append_json_string(s, frame.intensity_field);
  }
  const Completeness& c = frame.completeness;
  const bool complete = c.partial.empty() && c.columns_present >= c.columns_expected &&
                        c.missing_packets == 0;
  add(",\"completeness\":{\"packets\":");
  add_number(c.packets);
  add(",\"columns_expected\":");
  add_number(c.columns_expected);
  add(",\"columns_present\":");
  add_number(c.columns_present);
  add(",\"complete\":", complete ? "true" : "false", ",\"gaps\":{\"missing_packets\":");
  add_number(c.missing_packets);
  add(",\"out_of_order\":");
  add_number(c.out_of_order);
  add(",\"duplicate\":");
  add_number(c.duplicate);
  add("},\"partial_rotation\":");
  if (c.partial.empty()) add("null");
  else io::append_json_string(s, c.partial);
  add("}}");
  // Swapped: `frame` leaves with out's old buffers, for the stream to fill again.
  if (auto* image = std::get_if<RangeImage>(&out.frame)) std::swap(*image, frame.image);
  else out.frame = std::move(frame.image);
  out.frame_index = index;
  out.timestamp = frame.timestamp;
  std::swap(out.warnings, frame.warnings);
}

}  // namespace lidarq::pcap
