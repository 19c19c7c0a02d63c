// PCD, PLY and .label: bit-exact round trips through every encoding (synthetic clouds and a
// real KITTI frame), fields of unusual types and order, and every malformed input giving its
// one-line error, never a crash or an allocation the file cannot back.

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/labels.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;

using test::fixture;

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

template <class T>
void append(std::string& out, T v, bool big_endian = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

// Random points of awkward values: signed zeros, subnormals, huge and tiny magnitudes, NaN and
// infinity (binary encodings keep them bit for bit; projection drops them later).
PointCloud random_cloud(std::size_t n, bool with_ring, bool with_non_finite, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coord(-120.0f, 120.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.push_back(coord(rng), coord(rng), coord(rng) / 10, unit(rng));
    if (with_ring) c.ring.push_back(static_cast<uint16_t>(rng() % 65536));
  }
  const float specials[] = {-0.0f, std::numeric_limits<float>::denorm_min(), 3.0e38f, 1.0e-30f,
                            std::numeric_limits<float>::quiet_NaN(),
                            -std::numeric_limits<float>::infinity()};
  for (std::size_t k = 0; k < std::size(specials) && k < n; ++k) {
    if (!with_non_finite && !std::isfinite(specials[k])) continue;
    c.x[k] = specials[k];
    c.intensity[n - 1 - k] = specials[k];
  }
  return c;
}

// Bit-for-bit equality of two float channels (so NaN == NaN and -0 != +0).
::testing::AssertionResult same_bits(const std::vector<float>& a, const std::vector<float>& b,
                                     const char* what) {
  if (a.size() != b.size())
    return ::testing::AssertionFailure() << what << ": " << a.size() << " vs " << b.size() << " values";
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::bit_cast<uint32_t>(a[i]) != std::bit_cast<uint32_t>(b[i]))
      return ::testing::AssertionFailure() << what << "[" << i << "]: " << a[i] << " vs " << b[i];
  return ::testing::AssertionSuccess();
}

void expect_same_cloud(const PointCloud& a, const PointCloud& b, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_TRUE(same_bits(a.x, b.x, "x"));
  EXPECT_TRUE(same_bits(a.y, b.y, "y"));
  EXPECT_TRUE(same_bits(a.z, b.z, "z"));
  EXPECT_TRUE(same_bits(a.intensity, b.intensity, "intensity"));
  EXPECT_EQ(a.ring, b.ring);
}

// The result's error message, or a failure when it succeeded.
template <class T>
std::string error_of(const Result<T>& r) {
  if (r.ok()) return "(no error)";
  return r.error().message;
}

// ---------------------------------------------------------------- round trips

struct Encoding {
  std::string name;
  std::function<Status(const std::string&, const PointCloud&)> write;
  std::function<Result<PointCloud>(const std::string&)> read;
  bool text;  // text encodings cannot keep NaN payloads
};

std::vector<Encoding> encodings() {
  std::vector<Encoding> out;
  for (auto e : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed})
    out.push_back({std::string("pcd-") + to_string(e),
                   [e](const std::string& p, const PointCloud& c) { return write_pcd(p, c, e); },
                   [](const std::string& p) { return read_pcd(p); }, e == PcdEncoding::ascii});
  for (auto e : {PlyEncoding::ascii, PlyEncoding::binary_little_endian, PlyEncoding::binary_big_endian})
    out.push_back({std::string("ply-") + to_string(e),
                   [e](const std::string& p, const PointCloud& c) { return write_ply(p, c, e); },
                   [](const std::string& p) { return read_ply(p); }, e == PlyEncoding::ascii});
  return out;
}

TEST(Formats, SyntheticCloudsRoundTripBitExactThroughEveryEncoding) {
  for (const auto& enc : encodings()) {
    for (std::size_t n : {0u, 1u, 23u, 1000u}) {
      for (bool ring : {false, true}) {
        const std::string where = enc.name + " n=" + std::to_string(n) + (ring ? " ring" : "");
        PointCloud c = random_cloud(n, ring, /*with_non_finite=*/!enc.text, 7 + n);
        const std::string path = fixture("rt." + enc.name);
        ASSERT_TRUE(enc.write(path, c).ok()) << where;
        auto back = enc.read(path);
        ASSERT_TRUE(back.ok()) << where << ": " << back.error().message;
        expect_same_cloud(c, *back, where);
      }
    }
  }
}

TEST(Formats, TextEncodingsKeepNanAndInfinity) {
  PointCloud c;
  c.push_back(std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
              -std::numeric_limits<float>::infinity(), 0.5f);
  for (const auto& enc : encodings()) {
    if (!enc.text) continue;
    const std::string path = fixture("nan." + enc.name);
    ASSERT_TRUE(enc.write(path, c).ok());
    auto back = enc.read(path);
    ASSERT_TRUE(back.ok()) << enc.name << ": " << back.error().message;
    EXPECT_TRUE(std::isnan(back->x[0])) << enc.name;
    EXPECT_EQ(back->y[0], std::numeric_limits<float>::infinity()) << enc.name;
    EXPECT_EQ(back->z[0], -std::numeric_limits<float>::infinity()) << enc.name;
  }
}

TEST(Formats, KittiFrameConvertsToEveryFormatExactly) {
  LIDARQ_REQUIRE_DATA();
  auto frame = read_bin(test::data_path("kitti_hdl64/000000.bin"), BinFields::xyzi);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  ASSERT_GT(frame->size(), 100000u);
  for (const auto& enc : encodings()) {
    const std::string path = fixture("kitti." + enc.name);
    ASSERT_TRUE(enc.write(path, *frame).ok()) << enc.name;
    auto back = enc.read(path);
    ASSERT_TRUE(back.ok()) << enc.name << ": " << back.error().message;
    expect_same_cloud(*frame, *back, enc.name);
  }
  // KITTI's low-entropy float bits do compress.
  EXPECT_LT(fs::file_size(fixture("kitti.pcd-binary_compressed")),
            fs::file_size(fixture("kitti.pcd-binary")));
}

// ---------------------------------------------------------------- unusual layouts

// A PCD header for the given field lines and point count.
std::string pcd_header(const std::string& fields, const std::string& size, const std::string& type,
                       const std::string& count, std::size_t points, const std::string& data) {
  return "# hand-made\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type +
         "\nCOUNT " + count + "\nWIDTH " + std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 "
         "0\nPOINTS " + std::to_string(points) + "\nDATA " + data + "\n";
}

TEST(Pcd, FieldsInAnyOrderOfAnyTypeWithCountsAndPadding) {
  // ring:U1, padding:3 bytes, normal:F4 x3, reflectance:U1, z:F8, y:I2, x:F4
  const std::string header = pcd_header("ring _ normal reflectance z y x", "1 1 4 1 8 2 4",
                                        "U U F U F I F", "1 3 3 1 1 1 1", 2, "binary");
  std::string data;
  for (int i = 0; i < 2; ++i) {
    append<uint8_t>(data, static_cast<uint8_t>(30 + i));
    data.append(3, '\x7f');
    for (int k = 0; k < 3; ++k) append<float>(data, 9.0f);
    append<uint8_t>(data, static_cast<uint8_t>(200 + i));
    append<double>(data, -1.25 - i);
    append<int16_t>(data, static_cast<int16_t>(-300 - i));
    append<float>(data, 12.5f + i);
  }
  const std::string path = fixture("odd.pcd");
  write_bytes(path, header + data);
  auto c = read_pcd(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(c->x[i], 12.5f + i);
    EXPECT_EQ(c->y[i], -300.0f - i);
    EXPECT_EQ(c->z[i], -1.25f - i);
    EXPECT_EQ(c->intensity[i], 200.0f + i);
    EXPECT_EQ(c->ring[i], 30 + i);
  }

  // The same layout as ascii; COUNT 3 fields carry three values, of which none is used.
  const std::string text = pcd_header("ring _ normal reflectance z y x", "1 1 4 1 8 2 4",
                                      "U U F U F I F", "1 3 3 1 1 1 1", 2, "ascii") +
                           "30 0 0 0 9 9 9 200 -1.25 -300 12.5\n31 0 0 0 9 9 9 201 -2.25 -301 13.5\n";
  write_bytes(path, text);
  auto t = read_pcd(path);
  ASSERT_TRUE(t.ok()) << t.error().message;
  expect_same_cloud(*c, *t, "ascii vs binary");
}

TEST(Pcd, AcceptsOlderVersionsMissingOptionalLinesAndCrLf) {
  const std::string path = fixture("old.pcd");
  write_bytes(path, "VERSION .6\r\nFIELDS x y z\r\nSIZE 4 4 4\r\nTYPE F F F\r\nWIDTH 1\r\nDATA ascii\r\n1 2 3\r\n");
  auto c = read_pcd(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 1u);
  EXPECT_EQ(c->z[0], 3.0f);
  EXPECT_EQ(c->intensity[0], 0.0f);  // no intensity field: 0 per point
  EXPECT_FALSE(c->has_ring());
}

TEST(Ply, PropertiesOfEveryTypeListsAndOtherElements) {
  for (bool big : {false, true}) {
    std::string h = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                    " 1.0\ncomment made by hand\nobj_info none\n"
                    "element camera 1\nproperty list uchar int stuff\nproperty float fx\n"
                    "element vertex 2\nproperty double x\nproperty short y\nproperty int8 z\n"
                    "property list uint8 float32 normals\nproperty uchar i\nproperty uint16 ring\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    std::string d;
    append<uint8_t>(d, 2);  // camera: a list of 2 ints, then fx
    append<int32_t>(d, 7, big);
    append<int32_t>(d, 8, big);
    append<float>(d, 1.0f, big);
    for (int i = 0; i < 2; ++i) {
      append<double>(d, 1.5 + i, big);
      append<int16_t>(d, static_cast<int16_t>(-2 - i), big);
      append<int8_t>(d, static_cast<int8_t>(-3 - i));
      append<uint8_t>(d, static_cast<uint8_t>(i));  // i normals
      for (int k = 0; k < i; ++k) append<float>(d, 0.0f, big);
      append<uint8_t>(d, static_cast<uint8_t>(250 + i));
      append<uint16_t>(d, static_cast<uint16_t>(63 - i), big);
    }
    append<uint8_t>(d, 3);  // a face that is never read
    const std::string path = fixture("odd.ply");
    write_bytes(path, h + d);
    auto c = read_ply(path);
    ASSERT_TRUE(c.ok()) << c.error().message;
    ASSERT_EQ(c->size(), 2u);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(c->x[i], 1.5f + i) << big;
      EXPECT_EQ(c->y[i], -2.0f - i) << big;
      EXPECT_EQ(c->z[i], -3.0f - i) << big;
      EXPECT_EQ(c->intensity[i], 250.0f + i) << big;
      EXPECT_EQ(c->ring[i], 63 - i) << big;
    }
  }
  // ascii, rows not one per line
  const std::string path = fixture("odd_ascii.ply");
  write_bytes(path,
              "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
              "property list uchar int idx\nproperty float z\nproperty float reflectance\n"
              "end_header\n1 2 2 5 6 3 0.5\n4 5 0\n6 0.25\n");
  auto c = read_ply(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 2u);
  EXPECT_EQ(c->z[0], 3.0f);
  EXPECT_EQ(c->intensity[0], 0.5f);
  EXPECT_EQ(c->x[1], 4.0f);
  EXPECT_EQ(c->z[1], 6.0f);
  EXPECT_EQ(c->intensity[1], 0.25f);
}

// ---------------------------------------------------------------- malformed input

struct BadCase {
  std::string name;
  std::string bytes;
  std::string message;  // a substring the error must contain (after "<path>: ")
};

void expect_errors(const std::vector<BadCase>& cases, const char* ext,
                   Result<PointCloud> (*read)(const std::string&)) {
  for (const auto& c : cases) {
    const std::string path = fixture("bad_" + c.name + ext);
    write_bytes(path, c.bytes);
    auto r = read(path);
    ASSERT_FALSE(r.ok()) << c.name << " was read";
    const std::string& m = r.error().message;
    EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << c.name << ": " << m;
    EXPECT_NE(m.find(c.message), std::string::npos) << c.name << ": " << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << c.name << ": " << m;
  }
}

std::string xyzi_header(const std::string& data, std::size_t points) {
  return pcd_header("x y z intensity", "4 4 4 4", "F F F F", "1 1 1 1", points, data);
}

TEST(Pcd, MalformedInputsGiveOneLineErrors) {
  PointCloud one = random_cloud(100, false, false, 3);
  write_pcd(fixture("good.pcd"), one, PcdEncoding::binary_compressed).ok();
  const std::string compressed = read_bytes(fixture("good.pcd"));
  const std::size_t data_at = compressed.find("DATA binary_compressed\n") + 23;
  std::string bad_lzf = compressed;
  for (std::size_t k = data_at + 8; k < bad_lzf.size(); ++k) bad_lzf[k] = '\xff';
  std::string short_lzf = compressed;
  short_lzf.resize(short_lzf.size() - 10);
  std::string wrong_unpacked = compressed;
  wrong_unpacked[data_at + 4] ^= 1;

  const std::string huge = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                           "WIDTH 2147483648\nHEIGHT 1\nPOINTS 2147483648\nDATA ";
  std::string huge_compressed = huge + "binary_compressed\n";
  append<uint32_t>(huge_compressed, 10);
  append<uint32_t>(huge_compressed, 0);

  expect_errors(
      {
          {"empty", "", "without a DATA line"},
          {"truncated_header", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n", "header ends at byte 47 without a DATA line"},
          {"cut_mid_line", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYP", "header line 4: unknown keyword 'TYP'"},
          {"bad_data", xyzi_header("binary_lzma", 1), "header line 11: unknown DATA 'binary_lzma'"},
          {"size_count", pcd_header("x y z intensity", "4 4 4", "F F F F", "1 1 1 1", 1, "ascii"),
           "header line 4: SIZE has 3 entries for 4 fields"},
          {"type_count", pcd_header("x y z", "4 4 4", "F F", "1 1 1", 1, "ascii"),
           "header line 5: TYPE has 2 entries for 3 fields"},
          {"half_float", pcd_header("x y z", "4 2 4", "F F F", "1 1 1", 1, "ascii"),
           "field 'y' has TYPE F and SIZE 2"},
          {"zero_count", pcd_header("x y z", "4 4 4", "F F F", "1 0 1", 1, "ascii"),
           "header line 6: COUNT '0' of field 'y'"},
          {"points_mismatch",
           "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 10\nHEIGHT 2\nPOINTS 21\nDATA ascii\n",
           "header line 6: POINTS 21 but WIDTH 10 x HEIGHT 2 = 20"},
          {"twice", "FIELDS x y z\nFIELDS x y z\n", "header line 2: FIELDS given twice"},
          {"unknown_key", "FIELDS x y z\nCOLOUR red\n", "header line 2: unknown keyword 'COLOUR'"},
          {"version", "VERSION 0.8\n", "header line 1: unsupported VERSION '0.8'"},
          {"no_x", pcd_header("y z intensity", "4 4 4", "F F F", "1 1 1", 1, "ascii"),
           "no field 'x'"},
          {"two_x", pcd_header("x y z x", "4 4 4 4", "F F F F", "1 1 1 1", 1, "ascii"),
           "fields 'x' and 'x' both give x"},
          {"binary_truncated", xyzi_header("binary", 1000) + std::string(15984, '\0'),
           "data truncated at byte"},
          {"absurd_binary", huge + "binary\n" + std::string(1000, '\0'),
           "2147483648 points x 12 bytes need 25769803776 bytes"},
          {"absurd_ascii", huge + "ascii\n1 2 3\n", "cannot hold 2147483648 points"},
          {"absurd_compressed", huge_compressed, "uncompressed size 0 but 2147483648 points"},
          {"wrong_unpacked", wrong_unpacked, "uncompressed size 1601 but 100 points x 16 bytes need 1600"},
          {"bad_lzf", bad_lzf, "is corrupt"},
          {"short_lzf", short_lzf, "data truncated at byte"},
          {"ascii_short", xyzi_header("ascii", 2) + "1 2 3 4\n5 6 7\n", "data ends at line 13 after 1 of 2 points"},
          {"ascii_word", xyzi_header("ascii", 1) + "1 2 three 4\n", "line 12: 'three' (field 'z' of point 0) is not a number"},
          {"ascii_extra", xyzi_header("ascii", 1) + "1 2 3 4\n5\n", "line 13: more data than POINTS 1"},
          {"bad_ring", pcd_header("x y z ring", "4 4 4 4", "F F F U", "1 1 1 1", 1, "ascii") + "1 2 3 70000\n",
           "ring 70000 is not an integer in [0, 65535]"},
      },
      ".pcd", read_pcd);
}

TEST(Pcd, HugeUncompressedSizeIsRefusedBeforeAllocating) {
  // 2^28 points of 12 bytes: 3 GiB uncompressed, above the 1 GiB cap, in a 200-byte file.
  std::string f = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 268435456\nDATA binary_compressed\n";
  append<uint32_t>(f, 4);
  append<uint32_t>(f, 3221225472u);
  f += "abcd";
  const std::string path = fixture("cap.pcd");
  write_bytes(path, f);
  auto r = read_pcd(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("more than the 1073741824 this reader allows"), std::string::npos)
      << r.error().message;
}

std::string ply_xyz(const std::string& format, std::size_t n) {
  return "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(n) +
         "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
}

// The header from its first element on.
std::string vertex_part(const std::string& header) { return header.substr(header.find("element")); }

TEST(Ply, MalformedInputsGiveOneLineErrors) {
  expect_errors(
      {
          {"empty", "", "header line 1: not a PLY file"},
          {"not_ply", "PLY\nformat ascii 1.0\n", "header line 1: not a PLY file"},
          {"bad_format", "ply\nformat binary 1.0\nend_header\n", "header line 2: unknown format 'binary'"},
          {"bad_version", "ply\nformat ascii 2.0\nend_header\n", "header line 2: bad format line"},
          {"no_format", "ply\nelement vertex 0\nproperty float x\nend_header\n", "no format line"},
          {"no_end", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "without end_header"},
          {"bad_type", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float16 x\nend_header\n",
           "header line 4: unknown property type 'float16'"},
          {"orphan_property", "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
           "header line 3: property before any element"},
          {"bad_count", "ply\nformat ascii 1.0\nelement vertex -4\nend_header\n", "header line 3: bad element line"},
          {"float_list", "ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int a\nend_header\n",
           "header line 4: bad list property"},
          {"no_vertex", "ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no 'element vertex'"},
          {"no_x", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nproperty float z\nend_header\n",
           "header line 3: element vertex: no field 'x'"},
          {"truncated", ply_xyz("binary_little_endian", 10) + std::string(119, '\0'), "data truncated at byte"},
          {"absurd", ply_xyz("binary_big_endian", 4000000000u) + std::string(100, '\0'),
           "4000000000 vertices x at least 12 bytes"},
          {"absurd_ascii", ply_xyz("ascii", 4000000000u) + "1 2 3\n", "cannot hold 4000000000 vertices"},
          {"ascii_short", ply_xyz("ascii", 2) + "1 2 3\n4 5\n", "data ends at line 9 in vertex 1 of 2"},
          {"ascii_word", ply_xyz("ascii", 1) + "1 y 3\n", "line 8: 'y' (vertex 0, property 'y') is not a number"},
          {"list_truncated",
           "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uint int v\n" +
               vertex_part(ply_xyz("binary_little_endian", 0)) + std::string("\xff\xff\xff\x7f", 4),
           "data truncated at byte"},
          {"bad_ring", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                       "property float z\nproperty float ring\nend_header\n1 2 3 2.5\n",
           "ring 2.5 is not an integer"},
      },
      ".ply", read_ply);
}

TEST(Formats, EveryTruncationAndRandomByteFlipsFailCleanlyOrRead) {
  // Not a check of messages: that no prefix and no corruption of a valid file crashes, hangs
  // or allocates without bound (run under ASan with LIDARQ_SANITIZE=ON to see the latter).
  PointCloud c = random_cloud(12, true, false, 11);
  std::mt19937 rng(5);
  for (const auto& enc : encodings()) {
    const std::string path = fixture("mut." + enc.name);
    ASSERT_TRUE(enc.write(path, c).ok());
    const std::string good = read_bytes(path);
    std::size_t failures = 0;
    for (std::size_t len = 0; len < good.size(); ++len) {
      write_bytes(path, good.substr(0, len));
      failures += !enc.read(path).ok();
    }
    EXPECT_GT(failures, good.size() / 2) << enc.name;
    for (int trial = 0; trial < 300; ++trial) {
      std::string bad = good;
      for (int k = 0; k < 1 + trial % 4; ++k)
        bad[rng() % bad.size()] = static_cast<char>(rng() % 256);
      write_bytes(path, bad);
      auto r = enc.read(path);
      if (!r.ok()) EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << enc.name;
    }
  }
}

// ---------------------------------------------------------------- labels

TEST(Labels, ClassIsTheLow16BitsAndCountsMustMatch) {
  std::string bytes;
  for (uint32_t v : {0x00010028u, 110u, 0xFFFF006Fu}) append<uint32_t>(bytes, v);
  const std::string path = fixture("x.label");
  write_bytes(path, bytes);
  PointCloud c = random_cloud(3, false, false, 1);
  ASSERT_TRUE(attach_labels(c, path).ok());
  EXPECT_EQ(c.label, (std::vector<uint32_t>{40, 110, 111}));

  PointCloud four = random_cloud(4, false, false, 1);
  auto r = attach_labels(four, path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, path + ": 3 labels for 4 points");
  EXPECT_FALSE(four.has_labels());

  write_bytes(path, "abcdef");
  EXPECT_NE(error_of(read_labels(path)).find("6 bytes is not a multiple of 4"), std::string::npos);
}

TEST(Labels, WadsSnowFrameHasItsSnowLabels) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("wads_snow_sample/sample.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  ASSERT_TRUE(attach_labels(*cloud, test::data_path("wads_snow_sample/sample.label")).ok());
  ASSERT_EQ(cloud->label.size(), 115881u);
  EXPECT_EQ(std::count(cloud->label.begin(), cloud->label.end(), 110u), 14276);  // falling snow
  EXPECT_EQ(std::count(cloud->label.begin(), cloud->label.end(), 111u), 13943);  // accumulated
}

}  // namespace
}  // namespace lidarq
