// The readers: round trips through the fixture writers, exact values from hand-made bytes,
// every malformed-input error (naming the file, and the line or pixel), and the real frames.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;

using test::fixture;

ImageGeometry grid(int rows, int cols) {
  ImageGeometry g;
  g.rows = rows;
  g.cols = cols;
  return g;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string floats_bytes(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
}

// A .npy file from its parts, so each test can break exactly one of them.
std::string npy_bytes(const std::string& dict, const std::string& data, int major = 1) {
  std::string header = dict;
  const std::size_t preamble = major == 1 ? 10 : 12;
  header.append(63 - (preamble + header.size()) % 64, ' ');
  header.push_back('\n');
  std::string out = "\x93NUMPY";
  out.push_back(static_cast<char>(major));
  out.push_back('\0');
  const auto len = static_cast<uint32_t>(header.size());
  for (std::size_t i = 0; i < (major == 1 ? 2u : 4u); ++i)
    out.push_back(static_cast<char>((len >> (8 * i)) & 0xff));
  return out + header + data;
}

std::string npy_dict(const std::string& descr, const std::string& shape, bool fortran = false) {
  return "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") +
         ", 'shape': " + shape + ", }";
}

PointCloud small_cloud(bool with_ring) {
  PointCloud c;
  c.push_back(1.5f, -2.25f, 0.125f, 0.5f);
  c.push_back(-10.0f, 3.0e-8f, 7.0f, 255.0f);
  c.push_back(80.0f, 1.0f / 3.0f, -1.75f, 0.0f);
  if (with_ring) c.ring = {0, 31, 65535};
  return c;
}

void expect_same_cloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.x[i], b.x[i]) << "point " << i;
    EXPECT_EQ(a.y[i], b.y[i]) << "point " << i;
    EXPECT_EQ(a.z[i], b.z[i]) << "point " << i;
    EXPECT_EQ(a.intensity[i], b.intensity[i]) << "point " << i;
  }
  EXPECT_EQ(a.ring, b.ring);
}

// The error of a read expected to fail, with the checks every error shares.
template <class T>
Error expect_error(const Result<T>& r, const std::string& path, Errc code) {
  EXPECT_FALSE(r.ok()) << path << " was read without error";
  if (r.ok()) return {};
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_EQ(r.error().message.rfind(path + ":", 0), 0u)
      << "message does not start with the path: " << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << r.error().message;
  return r.error();
}

// ---- .bin ------------------------------------------------------------------------------------

TEST(BinReader, ReadsExactValuesOfHandMadeRecords) {
  const std::string path = fixture("exact.bin");
  write_text(path, floats_bytes({1, 2, 3, 0.25f, -4, -5, -6, 0.75f}));
  auto cloud = read_bin(path, BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  ASSERT_EQ(cloud->size(), 2u);
  EXPECT_EQ(cloud->x, (std::vector<float>{1, -4}));
  EXPECT_EQ(cloud->y, (std::vector<float>{2, -5}));
  EXPECT_EQ(cloud->z, (std::vector<float>{3, -6}));
  EXPECT_EQ(cloud->intensity, (std::vector<float>{0.25f, 0.75f}));
  EXPECT_FALSE(cloud->has_ring());
}

TEST(BinReader, RoundTripsBothLayouts) {
  for (BinFields fields : {BinFields::xyzi, BinFields::xyzir}) {
    SCOPED_TRACE(to_string(fields));
    const bool ring = fields == BinFields::xyzir;
    const std::string path = fixture(std::string("round.") + to_string(fields) + ".bin");
    ASSERT_TRUE(write_bin(path, small_cloud(ring), fields).ok());
    EXPECT_EQ(fs::file_size(path), 3u * (ring ? 20 : 16));
    auto back = read_bin(path, fields);
    ASSERT_TRUE(back.ok()) << back.error().message;
    expect_same_cloud(*back, small_cloud(ring));
  }
}

// Every bit pattern lands in its own field, whatever the count: the reader takes 8 records at a
// time with AVX2 and the rest one by one, so counts around multiples of 8 take both paths; a
// reused cloud (read_bin_into), larger before, keeps nothing of the last file.
TEST(BinReader, EveryRecordsBitsLandInTheirFieldsAtAnyCount) {
  const std::string path = fixture("bits.bin");
  PointCloud reused;
  ReadBuffers buffers;
  for (std::size_t n : {40u, 0u, 1u, 7u, 8u, 9u, 15u, 16u, 17u, 23u, 33u, 1001u}) {
    SCOPED_TRACE(std::to_string(n) + " records");
    std::vector<uint32_t> bits(4 * n);
    for (std::size_t i = 0; i < bits.size(); ++i)  // distinct patterns: NaNs, -0, denormals
      bits[i] = static_cast<uint32_t>(i * 0x9E3779B1u) ^ (i % 5 == 0 ? 0x7fc00000u : 0u);
    std::string bytes(bits.size() * 4, '\0');
    if (!bits.empty()) std::memcpy(bytes.data(), bits.data(), bytes.size());
    write_text(path, bytes);
    auto fresh = read_bin(path, BinFields::xyzi);
    ASSERT_TRUE(fresh.ok()) << fresh.error().message;
    ASSERT_TRUE(read_bin_into(path, BinFields::xyzi, reused, buffers).ok());
    for (const PointCloud* c : {&*fresh, &reused}) {
      ASSERT_EQ(c->size(), n);
      ASSERT_EQ(c->intensity.size(), n);
      const std::vector<float>* fields[] = {&c->x, &c->y, &c->z, &c->intensity};
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t k = 0; k < 4; ++k) {
          uint32_t got;
          std::memcpy(&got, &(*fields[k])[i], 4);
          ASSERT_EQ(got, bits[4 * i + k]) << "record " << i << " field " << k;
        }
    }
  }
}

TEST(BinReader, KeepsNonFiniteCoordinatesForProjectionToCount) {
  const std::string path = fixture("nan.bin");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  write_text(path, floats_bytes({nan, 0, 0, 1, INFINITY, 1, 1, 1}));
  auto cloud = read_bin(path, BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_TRUE(std::isnan(cloud->x[0]));
  EXPECT_TRUE(std::isinf(cloud->x[1]));
}

TEST(BinReader, EmptyFileIsAnEmptyCloud) {
  const std::string path = fixture("empty.bin");
  write_text(path, "");
  auto cloud = read_bin(path, BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->size(), 0u);
}

TEST(BinReader, SizeNotAMultipleOfTheRecord) {
  const std::string path = fixture("odd.bin");
  write_text(path, std::string(17, '\0'));
  auto e = expect_error(read_bin(path, BinFields::xyzi), path, Errc::parse);
  EXPECT_EQ(e.message,
            path + ": size 17 bytes is not a multiple of the 16-byte record (x y z intensity)");
  write_text(path, std::string(32, '\0'));
  e = expect_error(read_bin(path, BinFields::xyzir), path, Errc::parse);
  EXPECT_NE(e.message.find("20-byte record (x y z intensity ring)"), std::string::npos)
      << e.message;
}

TEST(BinReader, RejectsARingThatIsNotAnIntegerInRange) {
  const std::string path = fixture("ring.bin");
  for (float ring : {1.5f, -1.0f, 65536.0f, NAN, INFINITY}) {
    SCOPED_TRACE(ring);
    write_text(path, floats_bytes({1, 1, 1, 1, 3, 2, 2, 2, 2, ring}));
    auto e = expect_error(read_bin(path, BinFields::xyzir), path, Errc::parse);
    EXPECT_NE(e.message.find("point 1: ring"), std::string::npos) << e.message;
    EXPECT_NE(e.message.find("[0, 65535]"), std::string::npos) << e.message;
  }
}

TEST(BinWriter, RefusesXyzirWithoutRings) {
  EXPECT_FALSE(write_bin(fixture("noring.bin"), small_cloud(false), BinFields::xyzir).ok());
}

// ---- missing files and dispatch ---------------------------------------------------------------

TEST(ReadFrame, MissingFileSaysCannotOpen) {
  for (const char* name : {"missing.bin", "missing.csv", "missing.npy"}) {
    const std::string path = fixture(name);
    auto e = expect_error(read_frame(path), path, Errc::io);
    EXPECT_EQ(e.message, path + ": cannot open: No such file or directory");
  }
}

TEST(ReadFrame, DirectoryIsAnIoError) {
  const std::string path = fixture("adir.bin");
  fs::create_directories(path);
  auto e = expect_error(read_frame(path), path, Errc::io);
  EXPECT_NE(e.message.find("Is a directory"), std::string::npos) << e.message;
}

TEST(ReadFrame, UnknownExtensionIsUnsupported) {
  const std::string path = fixture("frame.las");
  write_text(path, "x");
  auto e = expect_error(read_frame(path), path, Errc::unsupported);
  EXPECT_NE(e.message.find("'.las'"), std::string::npos) << e.message;
}

TEST(ReadFrame, ChoosesTheReaderByExtensionIgnoringCase) {
  const PointCloud cloud = small_cloud(true);
  ASSERT_TRUE(write_bin(fixture("a.BIN"), cloud, BinFields::xyzi).ok());
  ASSERT_TRUE(write_csv(fixture("a.txt"), cloud).ok());
  ASSERT_TRUE(write_npy(fixture("a.npy"), RangeImage::empty(grid(2, 3))).ok());
  ASSERT_TRUE(write_pcd(fixture("a.pcd"), cloud).ok());
  ASSERT_TRUE(write_ply(fixture("a.ply"), cloud).ok());
  for (const char* name : {"a.pcd", "a.ply"}) {
    auto f = read_frame(fixture(name));
    ASSERT_TRUE(f.ok()) << f.error().message;
    EXPECT_EQ(std::get<PointCloud>(*f).x, cloud.x) << name;
  }
  auto bin = read_frame(fixture("a.BIN"));
  ASSERT_TRUE(bin.ok()) << bin.error().message;
  EXPECT_EQ(std::get<PointCloud>(*bin).size(), 3u);
  auto txt = read_frame(fixture("a.txt"));
  ASSERT_TRUE(txt.ok()) << txt.error().message;
  EXPECT_EQ(std::get<PointCloud>(*txt).ring, cloud.ring);
  auto npy = read_frame(fixture("a.npy"));
  ASSERT_TRUE(npy.ok()) << npy.error().message;
  EXPECT_EQ(std::get<RangeImage>(*npy).cols(), 3);
}

TEST(ReadFrame, PcdBinIsXyzirUnlessTheCallerSaysOtherwise) {
  const std::string path = fixture("sweep.pcd.bin");
  ASSERT_TRUE(write_bin(path, small_cloud(true), BinFields::xyzir).ok());
  auto frame = read_frame(path);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  expect_same_cloud(std::get<PointCloud>(*frame), small_cloud(true));

  ReadOptions as_given;
  as_given.pcd_bin_is_xyzir = false;
  as_given.bin_fields = BinFields::xyzi;
  expect_error(read_frame(path, as_given), path, Errc::parse);  // 60 bytes: not 16-byte records
}

// ---- .csv ------------------------------------------------------------------------------------

TEST(CsvReader, RoundTripsWithAndWithoutRing) {
  for (bool ring : {false, true}) {
    const std::string path = fixture(ring ? "round5.csv" : "round4.csv");
    ASSERT_TRUE(write_csv(path, small_cloud(ring)).ok());
    auto back = read_csv(path);
    ASSERT_TRUE(back.ok()) << back.error().message;
    expect_same_cloud(*back, small_cloud(ring));
  }
}

TEST(CsvReader, AcceptsHeaderCommentsBlankLinesAndMixedSeparators) {
  const std::string path = fixture("mixed.csv");
  write_text(path,
             "# exported by hand\n"
             "x, y, z, intensity\n"
             "\n"
             "1,2,3,4   # trailing comment\n"
             "  -1.5\t+2e1  3 0.5\r\n"
             "nan, inf, -inf, 0\n");
  auto c = read_csv(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->size(), 3u);
  EXPECT_EQ(c->x[0], 1.0f);
  EXPECT_EQ(c->intensity[0], 4.0f);
  EXPECT_EQ(c->x[1], -1.5f);
  EXPECT_EQ(c->y[1], 20.0f);
  EXPECT_EQ(c->intensity[1], 0.5f);
  EXPECT_TRUE(std::isnan(c->x[2]));
  EXPECT_EQ(c->y[2], INFINITY);
  EXPECT_EQ(c->z[2], -INFINITY);
  EXPECT_FALSE(c->has_ring());
}

TEST(CsvReader, MalformedLinesNameTheLineAndTheProblem) {
  struct Case {
    const char* text;
    const char* expected;  // after "<path>:"
  };
  const Case cases[] = {
      {"1,2,3,4\n1,2,3,4\n\n1,2,3\n", "4: expected 4 numbers like line 1, got 3"},
      {"# c\n1,2\n", "2: expected 3, 4 or 5 numbers, got 2"},
      {"1,2,3,4,5,6\n", "1: expected 3, 4 or 5 numbers, got 6"},
      {"1,2,3,4\n1,2,x3,4\n", "2: field 3 'x3' is not a number"},
      {"1,2,3,4\n1,2,,4\n", "2: field 3 is empty"},
      {"1,2,3,4,\n", "1: field 5 is empty"},
      {"1,2,3,4,1.5\n", "1: ring 1.5 is not an integer in [0, 65535]"},
      {"x,y,z,i\n1,2,3,4\nx,y,z,i\n", "3: field 1 'x' is not a number"},
      {"1,2,3,4\n1e999,2,3,4\n", "2: field 1 '1e999' is not a number"},
  };
  const std::string path = fixture("bad.csv");
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    write_text(path, c.text);
    auto e = expect_error(read_csv(path), path, Errc::parse);
    EXPECT_EQ(e.message, path + ":" + c.expected);
  }
}

// ---- .npy ------------------------------------------------------------------------------------

RangeImage small_image() {
  ImageGeometry g;
  g.rows = 3;
  g.cols = 5;
  RangeImage im = RangeImage::empty(g);
  for (int p = 0; p < g.pixels(); ++p) {
    im.range[p] = p % 4 == 0 ? 0.0f : 1.0f + 0.37f * p;
    im.intensity[p] = 0.01f * p;
  }
  return im;
}

TEST(NpyReader, RoundTripsFloat32AndFloat64) {
  ImageGeometry angles;
  angles.el_max_deg = 10;
  angles.el_min_deg = -30;
  for (NpyDtype dtype : {NpyDtype::float32, NpyDtype::float64}) {
    const std::string path = fixture(dtype == NpyDtype::float32 ? "f4.npy" : "f8.npy");
    ASSERT_TRUE(write_npy(path, small_image(), dtype).ok());
    auto im = read_npy_range_image(path, angles);
    ASSERT_TRUE(im.ok()) << im.error().message;
    EXPECT_EQ(im->rows(), 3);
    EXPECT_EQ(im->cols(), 5);
    EXPECT_EQ(im->geometry.el_max_deg, 10);
    EXPECT_EQ(im->geometry.el_min_deg, -30);
    EXPECT_EQ(im->range, small_image().range);
    EXPECT_EQ(im->intensity, small_image().intensity);
  }
}

TEST(NpyReader, WriterAlignsDataTo64Bytes) {
  const std::string path = fixture("aligned.npy");
  ASSERT_TRUE(write_npy(path, small_image()).ok());
  EXPECT_EQ((fs::file_size(path) - 3 * 5 * 2 * 4) % 64, 0u);
}

TEST(NpyReader, ReadsFortranOrderAndVersion2Headers) {
  // A 2x3 image stored column-major: element (u, v, c) at u + 2 * (v + 3 * c).
  std::vector<float> data(12);
  for (int u = 0; u < 2; ++u)
    for (int v = 0; v < 3; ++v) {
      data[u + 2 * v] = 10.0f * u + v + 1;          // range
      data[u + 2 * (v + 3)] = 0.5f * (u * 3 + v);  // intensity
    }
  for (int major : {1, 2, 3}) {
    SCOPED_TRACE(major);
    const std::string path = fixture("fortran" + std::to_string(major) + ".npy");
    write_text(path, npy_bytes(npy_dict("<f4", "(2, 3, 2)", true), floats_bytes(data), major));
    auto im = read_npy_range_image(path, {});
    ASSERT_TRUE(im.ok()) << im.error().message;
    for (int u = 0; u < 2; ++u)
      for (int v = 0; v < 3; ++v) {
        EXPECT_EQ(im->range_at(u, v), 10.0f * u + v + 1) << u << "," << v;
        EXPECT_EQ(im->intensity_at(u, v), 0.5f * (u * 3 + v)) << u << "," << v;
      }
  }
}

TEST(NpyReader, AcceptsNativeAndNotApplicableByteOrder) {
  for (const char* descr : {"=f4", "|f4"}) {
    const std::string path = fixture("order.npy");
    write_text(path, npy_bytes(npy_dict(descr, "(1, 1, 2)"), floats_bytes({2, 3})));
    auto im = read_npy_range_image(path, {});
    ASSERT_TRUE(im.ok()) << descr << ": " << im.error().message;
    EXPECT_EQ(im->range_at(0, 0), 2.0f);
  }
}

TEST(NpyReader, RefusesMalformedFilesBeforeAllocating) {
  const std::string eight(16, '\0');  // 1x1x2 float64 or 1x2x2 float32 of zeros
  struct Case {
    const char* name;
    std::string bytes;
    Errc code;
    const char* expected;  // a part of the message
  };
  const Case cases[] = {
      {"dtype", npy_bytes(npy_dict("<i4", "(1, 2, 2)"), eight), Errc::unsupported,
       "dtype '<i4' not supported (float32 or float64 expected"},
      {"big-endian", npy_bytes(npy_dict(">f4", "(1, 2, 2)"), eight), Errc::unsupported,
       "dtype '>f4' not supported"},
      {"shape3", npy_bytes(npy_dict("<f4", "(1, 1, 4)"), eight), Errc::parse,
       "shape (1, 1, 4) is not (rows, cols, 2)"},
      {"shape2", npy_bytes(npy_dict("<f4", "(2, 2)"), eight), Errc::parse,
       "shape (2, 2) is not (rows, cols, 2)"},
      {"shape1", npy_bytes(npy_dict("<f4", "(4,)"), eight), Errc::parse, "shape (4,) is not"},
      {"zero", npy_bytes(npy_dict("<f4", "(0, 2, 2)"), ""), Errc::parse, "rows, cols > 0"},
      {"truncated", npy_bytes(npy_dict("<f4", "(2, 2, 2)"), eight), Errc::parse,
       "truncated: shape (2, 2, 2) needs 32 bytes of data, the file has 16"},
      {"trailing", npy_bytes(npy_dict("<f4", "(1, 1, 2)"), eight), Errc::parse,
       "8 bytes after the (1, 1, 2) array"},
      {"absurd", npy_bytes(npy_dict("<f8", "(4000000000, 4000000000, 2)"), eight), Errc::parse,
       "too large"},
      {"huge", npy_bytes(npy_dict("<f8", "(40000, 40000, 2)"), eight), Errc::parse,
       "truncated: shape (40000, 40000, 2) needs 25600000000 bytes"},
      {"overflow", npy_bytes(npy_dict("<f8", "(99999999999999999999999, 2, 2)"), eight),
       Errc::parse, "bad header: 'shape' is not a tuple of integers"},
      {"magic", "\x93NUMPZ" + std::string(64, ' '), Errc::parse, "not a .npy file (bad magic)"},
      {"short", "\x93NUMPY\x01", Errc::parse, "truncated .npy preamble"},
      {"version", npy_bytes(npy_dict("<f4", "(1, 1, 2)"), eight, 4), Errc::unsupported,
       ".npy version 4.0 not supported"},
      {"headerlen", std::string("\x93NUMPY\x01\x00\xff\x7f{", 11), Errc::parse,
       "header of 32767 bytes runs past the end of the file"},
      {"dict", npy_bytes("{'descr': '<f4', 'shape': (1, 1, 2)}", eight), Errc::parse,
       "bad header: missing 'descr', 'fortran_order' or 'shape'"},
      {"syntax", npy_bytes("{'descr' '<f4'}", eight), Errc::parse,
       "bad header: expected ':' after 'descr'"},
      {"notdict", npy_bytes("[1, 2]", eight), Errc::parse, "bad header: expected '{'"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = fixture(std::string(c.name) + ".npy");
    write_text(path, c.bytes);
    auto e = expect_error(read_npy_range_image(path, {}), path, c.code);
    EXPECT_NE(e.message.find(c.expected), std::string::npos) << e.message;
  }
}

TEST(NpyReader, InvalidPixelsAreErrorsNamingThePixel) {
  struct Case {
    float range, intensity;
    const char* expected;
  };
  const Case cases[] = {
      {NAN, 0, "pixel (1,2) range is NaN"},
      {INFINITY, 0, "pixel (1,2) range is infinite"},
      {-1, 0, "pixel (1,2) range is negative"},
      {5, NAN, "pixel (1,2) intensity is not finite"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.expected);
    RangeImage im = small_image();
    im.range[1 * 5 + 2] = c.range;
    im.intensity[1 * 5 + 2] = c.intensity;
    const std::string path = fixture("pixel.npy");
    ASSERT_TRUE(write_npy(path, im).ok());
    auto e = expect_error(read_npy_range_image(path, {}), path, Errc::parse);
    EXPECT_EQ(e.message, path + ": " + c.expected);
  }
  // No return: the intensity of an empty pixel is not looked at.
  RangeImage im = small_image();
  im.range[0] = 0;
  im.intensity[0] = NAN;
  ASSERT_TRUE(write_npy(fixture("empty_nan.npy"), im).ok());
  EXPECT_TRUE(read_npy_range_image(fixture("empty_nan.npy"), {}).ok());
}

TEST(NpyReader, ElevationTableMustMatchTheRows) {
  const std::string path = fixture("table.npy");
  ASSERT_TRUE(write_npy(path, small_image()).ok());
  ImageGeometry angles;
  angles.row_elevation_deg = {2, 1};
  auto e = expect_error(read_npy_range_image(path, angles), path, Errc::invalid_argument);
  EXPECT_NE(e.message.find("3 rows"), std::string::npos) << e.message;
}

// ---- real frames -----------------------------------------------------------------------------

TEST(RealFrames, KittiPointCountIsFileSizeOver16) {
  LIDARQ_REQUIRE_DATA();
  for (int i = 0; i < 6; ++i) {
    const std::string path = test::data_path("kitti_hdl64/00000" + std::to_string(i) + ".bin");
    auto frame = read_frame(path);
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    const auto& cloud = std::get<PointCloud>(*frame);
    EXPECT_EQ(cloud.size(), fs::file_size(path) / 16) << path;
    EXPECT_GT(cloud.size(), 100000u);
    auto [lo, hi] = std::minmax_element(cloud.intensity.begin(), cloud.intensity.end());
    EXPECT_GE(*lo, 0.0f);
    EXPECT_LE(*hi, 1.0f);
  }
}

TEST(RealFrames, NuscenesIsFiveFloatsWithRings0To31) {
  LIDARQ_REQUIRE_DATA();
  std::string path;
  for (const auto& e : fs::directory_iterator(test::data_path("nuscenes_hdl32")))
    if (e.path().string().ends_with(".pcd.bin")) path = e.path().string();
  ASSERT_FALSE(path.empty());
  auto frame = read_frame(path);  // .pcd.bin: xyzir without being told
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  const auto& cloud = std::get<PointCloud>(*frame);
  EXPECT_EQ(cloud.size(), fs::file_size(path) / 20);
  EXPECT_EQ(cloud.size(), 34688u);
  ASSERT_TRUE(cloud.has_ring());
  auto [lo, hi] = std::minmax_element(cloud.ring.begin(), cloud.ring.end());
  EXPECT_EQ(*lo, 0);
  EXPECT_EQ(*hi, 31);
}

TEST(RealFrames, RadiateFogCsvHasRings0To31) {
  LIDARQ_REQUIRE_DATA();
  const std::string path = test::data_path("radiate_fog_hdl32/velo_lidar/000018.csv");
  std::ifstream in(path);
  const auto lines = static_cast<std::size_t>(
      std::count(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>(), '\n'));
  auto cloud = read_csv(path);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->size(), lines);
  ASSERT_TRUE(cloud->has_ring());
  EXPECT_EQ(*std::max_element(cloud->ring.begin(), cloud->ring.end()), 31);
}

TEST(RealFrames, WadsSnowFrameHas115881Points) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("wads_snow_sample/sample.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->size(), 115881u);
}

}  // namespace
}  // namespace lidarq
