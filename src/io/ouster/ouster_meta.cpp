// Ouster metadata JSON, both layouts.

#include "io/ouster/ouster_meta.hpp"

#include <climits>
#include <cstdint>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "lidarq/quote_bytes.hpp"

namespace lidarq::ouster {

namespace {

using Json = nlohmann::json;

// The first of `paths` (objects to look in, in order) that has `key`.
const Json* find(const std::vector<const Json*>& in, const char* key) {
  for (const Json* j : in)
    if (j && j->is_object() && j->contains(key)) return &(*j)[key];
  return nullptr;
}

const Json* member(const Json& j, const char* key) {
  return j.is_object() && j.contains(key) ? &j[key] : nullptr;
}

// A member that is not an integer of its type's range (nlohmann's get<int> casts a float or a
// larger integer, undefined behaviour beyond the range: 6.7e101 columns per packet).
struct NotAnInteger {
  const char* key;
};

int int_of(const Json& v, const char* key) {
  if (v.is_number_unsigned()) {
    if (const auto u = v.get<uint64_t>(); u <= static_cast<uint64_t>(INT_MAX)) return static_cast<int>(u);
  } else if (v.is_number_integer()) {
    if (const auto s = v.get<int64_t>(); s >= INT_MIN && s <= INT_MAX) return static_cast<int>(s);
  }
  throw NotAnInteger{key};
}

std::vector<int> ints_of(const Json& v, const char* key) {
  if (!v.is_array()) throw NotAnInteger{key};
  std::vector<int> out;
  out.reserve(v.size());
  for (const Json& e : v) out.push_back(int_of(e, key));
  return out;
}

uint64_t unsigned_of(const Json& v, const char* key) {
  if (v.is_number_unsigned()) return v.get<uint64_t>();
  if (v.is_number_integer() && v.get<int64_t>() >= 0) return static_cast<uint64_t>(v.get<int64_t>());
  throw NotAnInteger{key};
}

}  // namespace

const char* to_string(Profile p) {
  switch (p) {
    case Profile::legacy: return "LEGACY";
    case Profile::rng19_rfl8_sig16_nir16: return "RNG19_RFL8_SIG16_NIR16";
    case Profile::rng15_rfl8_nir8: return "RNG15_RFL8_NIR8";
    case Profile::rng19_rfl8_sig16_nir16_dual: return "RNG19_RFL8_SIG16_NIR16_DUAL";
  }
  return "?";
}

std::size_t Meta::column_bytes() const {
  const auto b = static_cast<std::size_t>(beams);
  switch (profile) {
    case Profile::legacy: return 16 + 12 * b + 4;
    case Profile::rng19_rfl8_sig16_nir16: return 12 + 12 * b;
    case Profile::rng15_rfl8_nir8: return 12 + 4 * b;
    case Profile::rng19_rfl8_sig16_nir16_dual: return 12 + 16 * b;
  }
  return 0;
}

std::size_t Meta::packet_bytes() const {
  const std::size_t cols = static_cast<std::size_t>(cols_per_packet) * column_bytes();
  return profile == Profile::legacy ? cols : 32 + cols + 32;
}

int Meta::window_columns() const {
  return window_end >= window_start ? window_end - window_start + 1
                                    : cols - window_start + window_end + 1;
}

double Meta::column_period_ns() const {
  return frame_rate_hz > 0 && cols > 0 ? 1e9 / (static_cast<double>(cols) * frame_rate_hz) : 0.0;
}

Result<Meta> parse_meta(const std::string& text) {
  Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return fail(Errc::parse, "not Ouster metadata: not a JSON object");
  const Json* info = member(j, "sensor_info");
  const Json* format = member(j, "lidar_data_format");
  if (!format) format = member(j, "data_format");
  const Json* beams = member(j, "beam_intrinsics");
  const Json* config = member(j, "config_params");
  const std::vector<const Json*> top{&j, info, beams, config};
  Meta m;
  try {
    if (const Json* v = find(top, "prod_line")) m.prod_line = v->get<std::string>();
    if (const Json* v = find(top, "prod_sn")) {
      m.serial = v->is_string() ? v->get<std::string>() : std::to_string(unsigned_of(*v, "prod_sn"));
    }
    if (const Json* v = find(top, "initialization_id")) m.init_id = unsigned_of(*v, "initialization_id");
    const Json* alt = find(top, "beam_altitude_angles");
    if (!alt || !alt->is_array() || alt->empty())
      return fail(Errc::parse, "Ouster metadata has no beam_altitude_angles");
    m.altitude_deg = alt->get<std::vector<double>>();
    m.beams = static_cast<int>(m.altitude_deg.size());
    std::string mode = "1024x10";
    if (const Json* v = find(top, "lidar_mode")) mode = v->get<std::string>();
    m.cols = std::atoi(mode.c_str());
    if (const auto x = mode.find('x'); x != std::string::npos) {
      const int rate = std::atoi(mode.c_str() + x + 1);
      if (rate > 0 && rate <= 100) m.frame_rate_hz = rate;
    }
    if (format) {
      if (const Json* v = member(*format, "pixels_per_column")) m.beams = int_of(*v, "pixels_per_column");
      if (const Json* v = member(*format, "columns_per_frame")) m.cols = int_of(*v, "columns_per_frame");
      if (const Json* v = member(*format, "columns_per_packet"))
        m.cols_per_packet = int_of(*v, "columns_per_packet");
      if (const Json* v = member(*format, "pixel_shift_by_row"))
        m.pixel_shift = ints_of(*v, "pixel_shift_by_row");
      if (const Json* v = member(*format, "column_window")) {
        auto w = ints_of(*v, "column_window");
        if (w.size() == 2) {
          m.window_start = w[0];
          m.window_end = w[1];
        }
      } else {
        m.window_end = m.cols - 1;
      }
      if (const Json* v = member(*format, "udp_profile_lidar")) {
        const std::string p = v->get<std::string>();
        if (p == "LEGACY") m.profile = Profile::legacy;
        else if (p == "RNG19_RFL8_SIG16_NIR16") m.profile = Profile::rng19_rfl8_sig16_nir16;
        else if (p == "RNG15_RFL8_NIR8") m.profile = Profile::rng15_rfl8_nir8;
        else if (p == "RNG19_RFL8_SIG16_NIR16_DUAL") m.profile = Profile::rng19_rfl8_sig16_nir16_dual;
        else return fail(Errc::unsupported, fmt::format("Ouster packet profile {} is not supported "
                                                         "(LEGACY, RNG19_RFL8_SIG16_NIR16, "
                                                         "RNG15_RFL8_NIR8, "
                                                         "RNG19_RFL8_SIG16_NIR16_DUAL are)",
                                                         quote_bytes(p)));
      }
    } else {
      m.window_end = m.cols - 1;
    }
    if (const Json* v = find(top, "udp_port_lidar"); v && v->is_number_integer())
      m.port = int_of(*v, "udp_port_lidar");
  } catch (const Json::exception& e) {
    return fail(Errc::parse, fmt::format("Ouster metadata has a value of the wrong type ({})",
                                         quote_bytes(e.what())));
  } catch (const NotAnInteger& e) {
    return fail(Errc::parse, fmt::format("Ouster metadata: {} is not an integer in range",
                                         e.key));
  }
  // The default shifts only for a beam count in range (a negative one was a length_error).
  if (m.pixel_shift.empty() && m.beams > 0 && m.beams <= 1024)
    m.pixel_shift.assign(static_cast<std::size_t>(m.beams), 0);
  if (m.beams <= 0 || m.beams > 1024 || static_cast<int>(m.altitude_deg.size()) != m.beams ||
      static_cast<int>(m.pixel_shift.size()) != m.beams)
    return fail(Errc::parse, fmt::format("Ouster metadata: {} beams (pixels_per_column, 1 to "
                                         "1024) but {} beam_altitude_angles and {} "
                                         "pixel_shift_by_row entries", m.beams,
                                         m.altitude_deg.size(), m.pixel_shift.size()));
  if (m.cols <= 0 || m.cols > 8192 || m.cols_per_packet <= 0 || m.cols_per_packet > m.cols)
    return fail(Errc::parse, fmt::format("Ouster metadata: {} columns per frame "
                                         "(columns_per_frame, 1 to 8192), {} per packet "
                                         "(columns_per_packet)", m.cols, m.cols_per_packet));
  if (m.window_start < 0 || m.window_end < 0 || m.window_start >= m.cols || m.window_end >= m.cols)
    return fail(Errc::parse, fmt::format("Ouster metadata: column window [{}, {}] outside {} "
                                         "columns", m.window_start, m.window_end, m.cols));
  return m;
}

}  // namespace lidarq::ouster
