#include "io/point_fields.hpp"

#include <algorithm>
#include <array>
#include <cctype>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io/file_bytes.hpp"
#include "io/text_cursor.hpp"
#include "lidarq/io.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq::io {

namespace {
constexpr std::array<const char*, 6> kChannelNames{"", "x", "y", "z", "intensity", "ring"};
}  // namespace

Channel channel_of(std::string_view name) {
  if (name == "x") return Channel::x;
  if (name == "y") return Channel::y;
  if (name == "z") return Channel::z;
  if (name == "intensity" || name == "reflectance" || name == "i") return Channel::intensity;
  if (name == "ring") return Channel::ring;
  return Channel::none;
}

}  // namespace lidarq::io

namespace lidarq {

const std::vector<std::string>& intensity_field_names() {
  static const std::vector<std::string> names = {"intensity", "reflectance", "reflectivity",
                                                 "remission", "scalar_Intensity", "signal", "i"};
  return names;
}

}  // namespace lidarq

namespace lidarq::io {

Status pick_intensity(std::vector<Channel>& channels, const std::vector<std::string>& names,
                      const std::string& wanted) {
  auto lower = [](std::string_view t) {
    std::string out(t);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
  };
  std::size_t best = names.size();
  std::size_t best_rank = intensity_field_names().size();
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (channels[k] == Channel::intensity) channels[k] = Channel::none;
    if (channels[k] != Channel::none) continue;
    if (!wanted.empty()) {
      if (names[k] == wanted || (best == names.size() && lower(names[k]) == lower(wanted)))
        best = k;
      continue;
    }
    const auto& known = intensity_field_names();
    for (std::size_t r = 0; r < best_rank; ++r)
      if (lower(names[k]) == lower(known[r])) {
        best = k;
        best_rank = r;
      }
  }
  if (best < names.size()) {
    channels[best] = Channel::intensity;
    return {};
  }
  if (wanted.empty()) return {};
  // A field the reader takes as a coordinate or the ring cannot be the intensity as well.
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == wanted && channels[k] != Channel::none)
      return fail(Errc::parse,
                  fmt::format("field '{}' is read as {}, so it cannot be the intensity "
                              "(--intensity-field); the fields are {}",
                              quote_bytes(wanted, kQuotedBytes),
                              kChannelNames[static_cast<std::size_t>(channels[k])],
                              quote_bytes(fmt::format("{}", fmt::join(names, ", ")), kQuotedBytes)));
  return fail(Errc::parse, fmt::format("no field '{}' (--intensity-field); the fields are {}",
                                       quote_bytes(wanted, kQuotedBytes),
                                       quote_bytes(fmt::format("{}", fmt::join(names, ", ")),
                                                   kQuotedBytes)));
}

Status check_channels(const std::vector<Channel>& channels, const std::vector<std::string>& names) {
  std::array<int, 6> first{-1, -1, -1, -1, -1, -1};
  for (std::size_t k = 0; k < channels.size(); ++k) {
    const auto c = static_cast<std::size_t>(channels[k]);
    if (channels[k] == Channel::none) continue;
    if (first[c] >= 0)
      return fail(Errc::parse, fmt::format("fields '{}' and '{}' both give {}",
                                           quote_bytes(names[first[c]], kQuotedBytes),
                                           quote_bytes(names[k], kQuotedBytes), kChannelNames[c]));
    first[c] = static_cast<int>(k);
  }
  for (const char* axis : {"x", "y", "z"})
    if (first[static_cast<std::size_t>(channel_of(axis))] < 0)
      return fail(Errc::parse, fmt::format("no field '{}' (x, y and z are required)", axis));
  return {};
}

CloudFiller::CloudFiller(std::size_t n, bool has_ring, bool has_intensity)
    : CloudFiller(PointCloud{}, n, has_ring, has_intensity) {}

CloudFiller::CloudFiller(PointCloud&& reuse, std::size_t n, bool has_ring, bool has_intensity)
    : cloud_(std::move(reuse)) {
  cloud_.has_intensity_field = has_intensity;
  cloud_.x.resize(n);
  cloud_.y.resize(n);
  cloud_.z.resize(n);
  // Every value is written (0 where the file has no intensity field, as resize gives a new one).
  cloud_.intensity.resize(n);
  if (!has_intensity) std::fill(cloud_.intensity.begin(), cloud_.intensity.end(), 0.0f);
  cloud_.ring.resize(has_ring ? n : 0);
  cloud_.label.clear();
}

void CloudFiller::put_float(Channel c, std::size_t i, float v) {
  switch (c) {
    case Channel::x: cloud_.x[i] = v; break;
    case Channel::y: cloud_.y[i] = v; break;
    case Channel::z: cloud_.z[i] = v; break;
    case Channel::intensity: cloud_.intensity[i] = v; break;
    case Channel::ring: case Channel::none: break;
  }
}

Status CloudFiller::put_text(Channel c, std::size_t i, std::string_view token, double value) {
  if (c == Channel::ring) return put_ring(i, value);
  // Straight to float: rounding the text to double first could, rarely, round twice.
  auto f = parse_float(token);
  put_float(c, i, f ? *f : static_cast<float>(value));  // out of float's range: +-inf
  return {};
}

Status CloudFiller::put_ring(std::size_t i, double v) {
  auto ring = ring_from_number(v);
  if (!ring) return ring.error().with_context(fmt::format("point {}", i));
  cloud_.ring[i] = *ring;
  return {};
}

Status check_writable(const std::string& path, const PointCloud& cloud) {
  const std::size_t n = cloud.size();
  if (cloud.y.size() != n || cloud.z.size() != n ||
      (!cloud.intensity.empty() && cloud.intensity.size() != n) ||
      (!cloud.ring.empty() && cloud.ring.size() != n))
    return fail(Errc::invalid_argument,
                fmt::format("{}: inconsistent cloud: {} x, {} y, {} z, {} intensity, {} ring", path,
                            n, cloud.y.size(), cloud.z.size(), cloud.intensity.size(),
                            cloud.ring.size()));
  return {};
}

void append_text_point(std::string& out, const PointCloud& cloud, std::size_t i) {
  // {} gives the shortest text that reads back as the same float.
  fmt::format_to(std::back_inserter(out), "{} {} {} {}", cloud.x[i], cloud.y[i], cloud.z[i],
                 intensity_or_zero(cloud, i));
  if (cloud.has_ring()) fmt::format_to(std::back_inserter(out), " {}", cloud.ring[i]);
  out.push_back('\n');
}

void append_binary_point(std::string& out, const PointCloud& cloud, std::size_t i, bool swap) {
  store(out, cloud.x[i], swap);
  store(out, cloud.y[i], swap);
  store(out, cloud.z[i], swap);
  store(out, intensity_or_zero(cloud, i), swap);
  if (cloud.has_ring()) store(out, cloud.ring[i], swap);
}

}  // namespace lidarq::io
