// sensor_msgs/PointCloud2 in both serializations (ROS 1: packed little-endian; ROS 2: CDR with
// its 4-byte encapsulation header and natural alignment), and the field decoding shared by
// every container.

#include "io/ros/pointcloud2.hpp"

#include <array>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <optional>
#include <utility>

#include <fmt/format.h>

#include "io/ros/byte_cursor.hpp"
#include "io/scalar.hpp"

namespace lidarq::ros {

namespace {

// A corrupt length must not make us allocate: no real cloud has more fields than this.
constexpr uint32_t kMaxFields = 1024;

std::optional<io::Scalar> scalar_of(uint8_t datatype) {
  switch (datatype) {
    case 1: return io::Scalar::i8;
    case 2: return io::Scalar::u8;
    case 3: return io::Scalar::i16;
    case 4: return io::Scalar::u16;
    case 5: return io::Scalar::i32;
    case 6: return io::Scalar::u32;
    case 7: return io::Scalar::f32;
    case 8: return io::Scalar::f64;
    default: return std::nullopt;
  }
}

/// A ROS 1 string: uint32 length, bytes (into `out`, reused; empty when it is cut).
void ros1_string(ByteCursor& c, std::string& out) {
  const uint32_t n = c.u32();
  if (n > c.left()) {
    c.skip(n);
    out.clear();
    return;
  }
  out.assign(c.bytes(n));
}

/// A CDR string: aligned uint32 length counting the NUL, the bytes, the NUL (into `out`).
void cdr_string(ByteCursor& c, std::size_t origin, std::string& out) {
  c.align(4, origin);
  const uint32_t n = c.u32();
  if (n > c.left()) {
    c.skip(n);
    out.clear();
    return;
  }
  std::string_view s = c.bytes(n);
  if (!s.empty() && s.back() == '\0') s.remove_suffix(1);
  out.assign(s);
}

/// The message's fields in order. The serializations differ only in ROS 1's header `seq`, in
/// CDR's strings (a counted NUL) and in CDR's alignment of each value to its size, counted
/// from `origin` (after the encapsulation header). Into `m`, reusing its strings and fields.
Status parse_fields(ByteCursor& c, bool cdr, std::size_t origin, PointCloud2Msg& m) {
  auto align = [&](std::size_t n) {
    if (cdr) c.align(n, origin);
  };
  auto string = [&](std::string& out) {
    if (cdr)
      cdr_string(c, origin, out);
    else
      ros1_string(c, out);
  };
  if (!cdr) c.u32();  // seq
  m.stamp_sec = cdr ? int64_t{c.i32()} : int64_t{c.u32()};
  m.stamp_nsec = c.u32();
  string(m.frame_id);
  align(4);
  m.height = c.u32();
  m.width = c.u32();
  const uint32_t nfields = c.u32();
  if (!c.ok()) return fail(Errc::parse, "PointCloud2 message ends inside its header");
  if (nfields > kMaxFields || nfields > c.left() / 13)
    return fail(Errc::parse, fmt::format("PointCloud2 claims {} fields", nfields));
  m.fields.resize(nfields);
  for (auto& f : m.fields) {
    string(f.name);
    align(4);
    f.offset = c.u32();
    f.datatype = c.u8();
    align(4);
    f.count = c.u32();
  }
  m.is_bigendian = c.u8() != 0;
  align(4);
  m.point_step = c.u32();
  m.row_step = c.u32();
  const uint32_t ndata = c.u32();
  m.data = c.bytes(ndata);
  m.is_dense = c.u8() != 0;
  if (!c.ok()) return fail(Errc::parse, "PointCloud2 message is shorter than its lengths say");
  return {};
}

Status parse_cdr(std::string_view bytes, PointCloud2Msg& m) {
  if (bytes.size() < 4) return fail(Errc::parse, "CDR message shorter than its 4-byte header");
  const auto kind = static_cast<uint8_t>(bytes[1]);
  if (bytes[0] != 0 || kind > 1)
    return fail(Errc::parse, fmt::format("CDR encapsulation {:#04x}{:02x} is not CDR_BE/CDR_LE",
                                         static_cast<uint8_t>(bytes[0]), kind));
  ByteCursor c(bytes, kind == 0);
  c.skip(4);
  return parse_fields(c, true, 4, m);
}

/// A field the decoder reads: where it is in a point and how to load it.
struct Slot {
  uint32_t offset = 0;
  io::Scalar type = io::Scalar::f32;
  bool present = false;
  const PointField2* field = nullptr;  // the message's field, when present
};

/// The first field of `names` that the message has.
template <std::size_t N>
Result<Slot> find_slot(const PointCloud2Msg& m, const std::array<std::string_view, N>& names) {
  for (std::string_view want : names) {
    for (const auto& f : m.fields) {
      if (f.name != want) continue;
      auto t = scalar_of(f.datatype);
      if (!t) return fail(Errc::parse, fmt::format("field '{}' has unknown datatype {}",
                                                   quote_bytes(f.name), f.datatype));
      return Slot{f.offset, *t, true, &f};
    }
  }
  return Slot{};
}

/// The message's field names, for a message saying which it has.
std::string field_names(const PointCloud2Msg& m) {
  std::string out;
  for (const auto& f : m.fields) {
    if (!out.empty()) out += ", ";
    out += f.name;
  }
  return quote_bytes(out.empty() ? std::string("none") : out, kQuotedBytes);
}

/// The intensity field named by --intensity-field (its exact name): an error listing the
/// message's fields when it has none of that name, or when that field is x, y, z or the ring.
/// `taken` pairs the slots already read with what they are read as.
Result<Slot> named_slot(const PointCloud2Msg& m, std::string_view wanted,
                        std::initializer_list<std::pair<const Slot*, const char*>> taken) {
  auto slot = find_slot(m, std::array<std::string_view, 1>{wanted});
  if (!slot) return slot;
  if (!slot->present)
    return fail(Errc::parse, fmt::format("no field '{}' (--intensity-field); the fields are {}",
                                         quote_bytes(wanted, kQuotedBytes), field_names(m)));
  for (const auto& [other, as] : taken)
    if (other->field == slot->field)
      return fail(Errc::parse, fmt::format("field '{}' is read as {}, so it cannot be the "
                                           "intensity (--intensity-field); the fields are {}",
                                           quote_bytes(wanted, kQuotedBytes), as, field_names(m)));
  return slot;
}

/// The layout most drivers publish (float32 x, y, z and intensity in the host's byte order, no
/// ring field): plain loads, no conversion per value. Rows are rings when `rows_are_rings`.
void decode_float32(const PointCloud2Msg& m, const Slot& x, const Slot& y, const Slot& z,
                    const Slot& in, bool rows_are_rings, PointCloud& cloud) {
  auto load = [](const char* p) {
    float v;
    std::memcpy(&v, p, sizeof v);
    return v;
  };
  std::size_t k = 0;
  for (uint32_t row = 0; row < m.height; ++row) {
    const char* p = m.data.data() + static_cast<std::size_t>(row) * m.row_step;
    for (uint32_t col = 0; col < m.width; ++col, ++k, p += m.point_step) {
      cloud.x[k] = load(p + x.offset);
      cloud.y[k] = load(p + y.offset);
      cloud.z[k] = load(p + z.offset);
      cloud.intensity[k] = in.present ? load(p + in.offset) : 0.0f;
      if (rows_are_rings) cloud.ring[k] = static_cast<uint16_t>(row);
    }
  }
}

}  // namespace

bool is_pointcloud2_type(std::string_view type) {
  return type == "sensor_msgs/PointCloud2" || type == "sensor_msgs/msg/PointCloud2";
}

Status parse_pointcloud2_into(std::string_view bytes, MessageEncoding encoding, PointCloud2Msg& m) {
  if (encoding == MessageEncoding::cdr) return parse_cdr(bytes, m);
  ByteCursor c(bytes);
  return parse_fields(c, false, 0, m);
}

Result<PointCloud2Msg> parse_pointcloud2(std::string_view bytes, MessageEncoding encoding) {
  PointCloud2Msg m;
  LIDARQ_TRY(parse_pointcloud2_into(bytes, encoding, m));
  return m;
}

Result<PointCloud> decode_pointcloud2(const PointCloud2Msg& m, std::string_view intensity_field) {
  PointCloud cloud;
  LIDARQ_TRY(decode_pointcloud2_into(m, cloud, intensity_field));
  return cloud;
}

Status decode_pointcloud2_into(const PointCloud2Msg& m, PointCloud& cloud,
                               std::string_view intensity_field) {
  // Every field is checked, read or not: a layout that lies about one cannot be trusted.
  for (const auto& f : m.fields) {
    auto t = scalar_of(f.datatype);
    if (!t)
      return fail(Errc::parse, fmt::format("field '{}' has unknown datatype {}",
                                           quote_bytes(f.name), f.datatype));
    const uint64_t end = uint64_t{f.offset} + uint64_t{io::size_of(*t)} * std::max(f.count, 1u);
    if (end > m.point_step)
      return fail(Errc::parse,
                  fmt::format("field '{}' (offset {}, {} x {} bytes) passes point_step {}",
                              quote_bytes(f.name), f.offset, std::max(f.count, 1u),
                              io::size_of(*t), m.point_step));
  }
  const uint64_t row_bytes = uint64_t{m.width} * m.point_step;
  if (m.height > 0 && m.width > 0 && row_bytes > m.row_step)
    return fail(Errc::parse, fmt::format("row_step {} is less than width {} x point_step {}",
                                         m.row_step, m.width, m.point_step));
  const uint64_t need = uint64_t{m.row_step} * m.height;
  if (m.data.size() < need)
    return fail(Errc::parse,
                fmt::format("data is {} bytes, shorter than row_step {} x height {} = {}",
                            m.data.size(), m.row_step, m.height, need));

  auto x = find_slot(m, std::array<std::string_view, 1>{"x"});
  auto y = find_slot(m, std::array<std::string_view, 1>{"y"});
  auto z = find_slot(m, std::array<std::string_view, 1>{"z"});
  auto ring = find_slot(m, std::array<std::string_view, 3>{"ring", "channel", "laser_id"});
  for (auto* s : {&x, &y, &z, &ring})
    if (!*s) return s->error();
  if (!x->present || !y->present || !z->present)
    return fail(Errc::parse, "PointCloud2 has no x, y and z fields");
  auto in = intensity_field.empty()
                ? find_slot(m, std::array<std::string_view, 3>{"intensity", "reflectivity", "i"})
                : named_slot(m, intensity_field,
                             {{&*x, "x"}, {&*y, "y"}, {&*z, "z"}, {&*ring, "the ring"}});
  if (!in) return in.error();

  const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
  // Every member anew: the cloud may hold the last message's points (resize keeps capacity).
  // A message without an intensity field decodes as zeros and says it has none (as PCD and
  // PLY clouds do), so the intensity multiplier's check names what is missing.
  cloud.has_intensity_field = in->present;
  cloud.label.clear();
  // No points, whatever the height: walking 2^32 empty rows took the fuzzer past its timeout.
  const bool organized = m.height > 1;
  const bool has_ring = n > 0 && (ring->present || (organized && m.height <= 65536));
  cloud.x.resize(n);
  cloud.y.resize(n);
  cloud.z.resize(n);
  cloud.intensity.resize(n);
  cloud.ring.resize(has_ring ? n : 0);
  if (n == 0) return {};
  const bool swap = m.is_bigendian;  // the host is little-endian (scalar.hpp)
  const auto f32 = io::Scalar::f32;
  if (!swap && !ring->present && x->type == f32 && y->type == f32 && z->type == f32 &&
      (!in->present || in->type == f32)) {
    decode_float32(m, *x, *y, *z, *in, has_ring, cloud);
    return {};
  }
  std::size_t k = 0;
  for (uint32_t row = 0; row < m.height; ++row) {
    const char* p = m.data.data() + static_cast<std::size_t>(row) * m.row_step;
    for (uint32_t col = 0; col < m.width; ++col, ++k, p += m.point_step) {
      cloud.x[k] = io::load_float(p + x->offset, x->type, swap);
      cloud.y[k] = io::load_float(p + y->offset, y->type, swap);
      cloud.z[k] = io::load_float(p + z->offset, z->type, swap);
      cloud.intensity[k] = in->present ? io::load_float(p + in->offset, in->type, swap) : 0.0f;
      if (!has_ring) continue;
      if (ring->present) {
        const double r = io::load_double(p + ring->offset, ring->type, swap);
        if (!(r >= 0 && r <= std::numeric_limits<uint16_t>::max()))
          return fail(Errc::parse, fmt::format("point {}: ring {} is not in [0, 65535]", k, r));
        cloud.ring[k] = static_cast<uint16_t>(r);
      } else {
        cloud.ring[k] = static_cast<uint16_t>(row);
      }
    }
  }
  return {};
}

}  // namespace lidarq::ros
