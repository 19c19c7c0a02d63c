// Packet captures: real Ouster and Velodyne captures decoded into the native image (frame
// counts, beam tables from the metadata, destaggering), and Velodyne packets built here from
// the manuals' layouts, whose decoded pixels are checked against values computed in the test;
// read into one recycled frame, the same frames with no allocation (bench/alloc_counter.cpp).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/alloc_counter.hpp"
#include "io/pcap/udp_capture.hpp"
#include "io/velodyne/hdl64_calibration.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/packet_stream.hpp"
#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "lidarq_test_capture";
  fs::create_directories(dir);
  return dir / name;
}

struct Read {
  std::vector<SourceFrame> frames;
  std::optional<Error> error;
  std::string kind;
};

Read read_all(const std::string& path, SourceOptions options = {}) {
  Read out;
  auto source = open_frame_source(path, default_frame_setup(), options);
  if (!source) {
    out.error = source.error();
    return out;
  }
  while (auto f = (*source)->next()) {
    if (!*f) {
      out.error = f->error();
      break;
    }
    out.frames.push_back(std::move(**f));
  }
  out.kind = (*source)->kind();
  return out;
}

const RangeImage& image_of(const SourceFrame& f) { return std::get<RangeImage>(f.frame); }
Json fields_of(const SourceFrame& f) { return Json::parse(f.record_fields); }
bool has_warning(const SourceFrame& f, const std::string& kind) {
  return std::any_of(f.warnings.begin(), f.warnings.end(),
                     [&](const FrameWarning& w) { return w.kind == kind; });
}
// The decoder's warnings: all but the setup's ("sensor_preset", which read_all's default
// hdl64 setup gives every capture of another sensor; tested on its own below).
std::vector<FrameWarning> decoder_warnings(const SourceFrame& f) {
  std::vector<FrameWarning> out;
  for (const auto& w : f.warnings)
    if (w.kind != "sensor_preset") out.push_back(w);
  return out;
}

// ---- Ouster, real captures ------------------------------------------------------------------

std::string ouster_dir() { return test::data_path("ouster_pcaps"); }

TEST(OusterCapture, EveryCaptureGivesItsFramesWithTheMetadataBeams) {
  if (!fs::is_directory(ouster_dir())) GTEST_SKIP() << "no " << ouster_dir();
  // capture -> (metadata, frames): six captures, eight full frames.
  const std::map<std::string, std::pair<std::string, int>> captures = {
      {"OS-0-128-U1_v2.3.0_1024x10.pcap", {"OS-0-128-U1_v2.3.0_1024x10.json", 1}},
      {"OS-0-32-U1_v2.2.0_1024x10.pcap", {"OS-0-32-U1_v2.2.0_1024x10.json", 1}},
      {"OS-1-128_v2.3.0_1024x10_lb_n3.pcap", {"OS-1-128_v2.3.0_1024x10.json", 3}},
      {"OS-1-32-G_v2.1.1_1024x10.pcap", {"OS-1-32-G_v2.1.1_1024x10.json", 1}},
      {"OS-2-128-U1_v2.3.0_1024x10.pcap", {"OS-2-128-U1_v2.3.0_1024x10.json", 1}},
      {"OS-2-32-U0_v2.0.0_1024x10.pcap", {"OS-2-32-U0_v2.0.0_1024x10.json", 1}},
  };
  int total = 0;
  for (const auto& [pcap, expect] : captures) {
    SCOPED_TRACE(pcap);
    const Read r = read_all(ouster_dir() + "/" + pcap);
    ASSERT_FALSE(r.error) << r.error->message;
    EXPECT_EQ(r.kind, "ouster-pcap");
    ASSERT_EQ(static_cast<int>(r.frames.size()), expect.second);
    total += static_cast<int>(r.frames.size());
    std::ifstream in(ouster_dir() + "/" + expect.first);
    const Json meta = Json::parse(in);
    std::vector<double> alt = meta["beam_altitude_angles"].get<std::vector<double>>();
    std::sort(alt.begin(), alt.end(), std::greater<>());
    for (std::size_t i = 0; i < r.frames.size(); ++i) {
      const SourceFrame& f = r.frames[i];
      EXPECT_EQ(f.frame_index, static_cast<int64_t>(i));
      const RangeImage& im = image_of(f);
      EXPECT_EQ(im.rows(), static_cast<int>(alt.size()));
      EXPECT_EQ(im.cols(), 1024);
      EXPECT_EQ(im.geometry.row_elevation_deg, alt) << "every row's elevation is its beam's";
      const Json fields = fields_of(f);
      EXPECT_EQ(fields["sensor"]["serial"], meta["prod_sn"]);
      EXPECT_EQ(fields["sensor"]["model"], meta["prod_line"]);
      EXPECT_EQ(fields["completeness"]["columns_present"], 1024);
      EXPECT_EQ(fields["completeness"]["packets"], 64);
      EXPECT_TRUE(decoder_warnings(f).empty());
      const auto returns = std::count_if(im.range.begin(), im.range.end(), [](float v) { return v > 0; });
      EXPECT_GT(returns, im.range.size() / 4) << "most pixels have a return";
      EXPECT_TRUE(f.timestamp.has_value());
    }
  }
  EXPECT_EQ(total, 8);
}

// Mean |range difference| of vertically adjacent pixels that both have a return, reading row u
// at column v + sign * shift[u] (sign 1 undoes the destaggering).
double roughness(const RangeImage& im, const std::vector<int>& shift, int sign) {
  double sum = 0;
  long n = 0;
  const int w = im.cols();
  auto at = [&](int u, int v) {
    const int s = sign * shift[static_cast<std::size_t>(u)];
    return im.range_at(u, ((v + s) % w + w) % w);
  };
  for (int u = 0; u + 1 < im.rows(); ++u) {
    for (int v = 0; v < w; ++v) {
      const float a = at(u, v), b = at(u + 1, v);
      if (a > 0 && b > 0) {
        sum += std::abs(a - b);
        ++n;
      }
    }
  }
  return sum / static_cast<double>(n);
}

TEST(OusterCapture, DestaggeredImageIsContinuous) {
  const std::string pcap = ouster_dir() + "/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  std::ifstream in(ouster_dir() + "/OS-1-128_v2.3.0_1024x10.json");
  const Json meta = Json::parse(in);
  const auto shift = meta["data_format"]["pixel_shift_by_row"].get<std::vector<int>>();
  const Read r = read_all(pcap);
  ASSERT_FALSE(r.error);
  ASSERT_FALSE(r.frames.empty());
  const RangeImage& im = image_of(r.frames[0]);
  // Undoing the shift (reading column v + shift) gives back the staggered image.
  const double destaggered = roughness(im, shift, 0);
  const double staggered = roughness(im, shift, 1);
  EXPECT_LT(destaggered * 2.0, staggered) << destaggered << " vs " << staggered;
}

TEST(OusterCapture, FragmentedAndReorderedDatagramsDecodeTheSame) {
  const std::string pcap = ouster_dir() + "/OS-1-32-G_v2.1.1_1024x10.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  auto reader = pcap::UdpCaptureReader::open(pcap);
  ASSERT_TRUE(reader.ok());
  std::vector<pcap::DatagramToWrite> datagrams;
  while (true) {
    auto d = reader->next();
    ASSERT_TRUE(d.ok());
    if (!d->has_value()) break;
    datagrams.push_back({(*d)->time, (*d)->dst_port, (*d)->payload});
  }
  const fs::path out = scratch("fragmented.pcap");
  // Fragments of 1500-byte IP packets, each datagram's last fragment first.
  ASSERT_TRUE(pcap::write_udp_capture(out.string(), datagrams, 1500, true).ok());
  SourceOptions options;
  options.capture.meta = ouster_dir() + "/OS-1-32-G_v2.1.1_1024x10.json";
  const Read a = read_all(pcap);
  const Read b = read_all(out.string(), options);
  ASSERT_FALSE(b.error) << b.error->message;
  ASSERT_EQ(a.frames.size(), b.frames.size());
  EXPECT_EQ(image_of(a.frames[0]).range, image_of(b.frames[0]).range);
  EXPECT_EQ(image_of(a.frames[0]).intensity, image_of(b.frames[0]).intensity);
}

// A packet repeated after its frame was whole (a switch's or a replay's duplicate) is counted,
// in the next frame, as a late packet of the frame before is: it was dropped without a word.
TEST(OusterCapture, DuplicateOfAFinishedFramesPacketIsCounted) {
  const std::string pcap = ouster_dir() + "/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";  // 3 frames
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  auto reader = pcap::UdpCaptureReader::open(pcap);
  ASSERT_TRUE(reader.ok());
  std::vector<pcap::DatagramToWrite> datagrams;
  int lidar = 0;
  while (true) {
    auto d = reader->next();
    ASSERT_TRUE(d.ok());
    if (!d->has_value()) break;
    datagrams.push_back({(*d)->time, (*d)->dst_port, (*d)->payload});
    if ((*d)->dst_port == 7502 && ++lidar == 64) datagrams.push_back(datagrams.back());  // frame 0's last
  }
  const fs::path out = scratch("OS-1-128_duplicate.pcap");
  ASSERT_TRUE(pcap::write_udp_capture(out.string(), datagrams).ok());
  SourceOptions options;
  options.capture.meta = ouster_dir() + "/OS-1-128_v2.3.0_1024x10.json";
  const Read r = read_all(out.string(), options);
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(fields_of(r.frames[0])["completeness"]["gaps"]["duplicate"], 0);
  EXPECT_EQ(fields_of(r.frames[1])["completeness"]["gaps"]["duplicate"], 1);
  EXPECT_TRUE(has_warning(r.frames[1], "duplicate_packets"));
  EXPECT_EQ(fields_of(r.frames[1])["completeness"]["columns_present"], 1024);
  EXPECT_EQ(fields_of(r.frames[2])["completeness"]["gaps"]["duplicate"], 0);
}

TEST(OusterCapture, MetadataOfAnotherSensorIsAnErrorNamingBoth) {
  const std::string pcap = ouster_dir() + "/OS-2-128-U1_v2.3.0_1024x10.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  SourceOptions options;
  options.capture.meta = ouster_dir() + "/OS-0-32-U1_v2.2.0_1024x10.json";
  const Read r = read_all(pcap, options);
  ASSERT_TRUE(r.error);
  EXPECT_NE(r.error->message.find("OS-2-128-U1_v2.3.0_1024x10.pcap"), std::string::npos);
  EXPECT_NE(r.error->message.find("OS-0-32-U1_v2.2.0_1024x10.json"), std::string::npos);
  EXPECT_NE(r.error->message.find("does not match"), std::string::npos) << r.error->message;
}

// The capture's own metadata with its lidar_mode and column count changed: metadata of the same
// profile and beams, paired with a capture of another mode. Without the check it read as frames
// missing half their columns (2048) or as whole frames of the first half (512, the rest dropped
// as stragglers).
TEST(OusterCapture, MetadataOfAnotherModeIsAnErrorNamingBoth) {
  const std::string pcap = ouster_dir() + "/OS-1-32-G_v2.1.1_1024x10.pcap";  // 1024 x 10 Hz
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  std::ifstream in(ouster_dir() + "/OS-1-32-G_v2.1.1_1024x10.json");
  const Json own = Json::parse(in);
  struct Case {
    std::string mode;
    int cols;
    std::string says;
  };
  for (const Case& k : {Case{"2048x10", 2048, "2048 columns at 10 Hz"},
                        Case{"512x10", 512, "512 columns at 10 Hz"},
                        Case{"1024x20", 1024, "1024 columns at 20 Hz"},
                        // The same column period as the capture's: its column numbers tell.
                        Case{"512x20", 512, "512 columns per frame, a packet carries column 512"}}) {
    Json meta = own;
    meta["lidar_mode"] = k.mode;
    meta["data_format"]["columns_per_frame"] = k.cols;
    meta["data_format"]["column_window"] = {0, k.cols - 1};
    const fs::path path = scratch("meta_" + k.mode + ".json");
    std::ofstream(path) << meta.dump();
    SourceOptions options;
    options.capture.meta = path.string();
    const Read r = read_all(pcap, options);
    ASSERT_TRUE(r.error) << k.mode << ": " << r.frames.size() << " frames";
    EXPECT_NE(r.error->message.find("OS-1-32-G_v2.1.1_1024x10.pcap"), std::string::npos);
    EXPECT_NE(r.error->message.find("meta_" + k.mode + ".json does not match"), std::string::npos)
        << r.error->message;
    EXPECT_NE(r.error->message.find(k.says), std::string::npos) << r.error->message;
  }
  // Another unit's metadata of the same shape but 20 Hz.
  SourceOptions options;
  options.capture.meta = ouster_dir() + "/OS-2-32-U0_v2.0.0_1024x10.json";
  const Read r = read_all(pcap, options);
  ASSERT_TRUE(r.error);
  EXPECT_NE(r.error->message.find("97.6 us apart"), std::string::npos) << r.error->message;
}

TEST(OusterCapture, TruncatedCaptureMarksItsLastFrame) {
  const std::string pcap = ouster_dir() + "/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  const fs::path cut = scratch("OS-1-128_v2.3.0_1024x10_cut.pcap");
  {
    std::ifstream in(pcap, std::ios::binary);
    std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
    bytes.resize(bytes.size() * 5 / 6 + 7);  // mid-record
    std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  SourceOptions options;
  options.capture.meta = ouster_dir() + "/OS-1-128_v2.3.0_1024x10.json";
  const Read r = read_all(cut.string(), options);
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_TRUE(decoder_warnings(r.frames[0]).empty());
  const SourceFrame& last = r.frames.back();
  EXPECT_TRUE(has_warning(last, "truncated_capture"));
  EXPECT_EQ(fields_of(last)["completeness"]["partial_rotation"], "last");
  EXPECT_LT(fields_of(last)["completeness"]["columns_present"].get<int>(), 1024);
  const std::string message = [&] {
    for (const auto& w : last.warnings)
      if (w.kind == "truncated_capture") return w.message;
    return std::string();
  }();
  EXPECT_EQ(message.find(cut.string()), std::string::npos) << message;  // the record names it

  // score and scan: every frame scored, and one stderr line says the capture is cut short
  // (a capture's own warnings were in its records only).
  const std::string meta = " --meta " + options.capture.meta + " ";
  for (const std::string& command :
       std::vector<std::string>{"score", "scan --force --output " + scratch("cut.jsonl").string()}) {
    SCOPED_TRACE(command);
    const auto r = test::run_cli(command + " --backend cpu --sensor os1-128" + meta + cut.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::size_t lines = 0;
    for (std::size_t at = r.err.find("[truncated_capture"); at != std::string::npos;
         at = r.err.find("[truncated_capture", at + 1))
      ++lines;
    EXPECT_EQ(lines, 1u) << r.err;
    EXPECT_NE(r.err.find(cut.string() + ": warning: capture cut short or corrupt"), std::string::npos) << r.err;
  }
}

TEST(OusterCapture, IntensityFieldChoosesSignalOrReflectivity) {
  const std::string pcap = ouster_dir() + "/OS-2-128-U1_v2.3.0_1024x10.pcap";  // RNG19: both
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  auto read_first = [&](const std::string& field) -> Result<RangeImage> {
    SourceOptions options;
    options.capture.intensity_field = field;
    auto source = open_frame_source(pcap, default_frame_setup(), options);
    if (!source) return source.error();
    auto f = (*source)->next();
    if (!f) return fail(Errc::internal, "no frame");
    if (!*f) return f->error();
    return std::get<RangeImage>((**f).frame);
  };
  auto signal = read_first("");
  auto reflectivity = read_first("reflectivity");
  ASSERT_TRUE(signal.ok() && reflectivity.ok());
  EXPECT_EQ(signal->range, reflectivity->range);
  EXPECT_NE(signal->intensity, reflectivity->intensity);
  // RNG19's reflectivity is 8 bits; its signal is not.
  EXPECT_LE(*std::max_element(reflectivity->intensity.begin(), reflectivity->intensity.end()), 255.f);
  EXPECT_GT(*std::max_element(signal->intensity.begin(), signal->intensity.end()), 255.f);
  auto bad = read_first("nir_or_whatever");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("signal or reflectivity"), std::string::npos) << bad.error().message;
}

// ---- Velodyne, the real partial HDL-32E capture ----------------------------------------------

TEST(VelodyneCapture, PartialHdl32eIsTwoMarkedFramesOnTheManualsBeams) {
  const std::string pcap = test::data_path("velodyne_pcaps/hdl32e_partial.pcap");
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  const Read r = read_all(pcap);
  ASSERT_FALSE(r.error) << r.error->message;
  EXPECT_EQ(r.kind, "velodyne-pcap");
  ASSERT_EQ(r.frames.size(), 2u);
  EXPECT_EQ(fields_of(r.frames[0])["completeness"]["partial_rotation"], "first");
  EXPECT_EQ(fields_of(r.frames[1])["completeness"]["partial_rotation"], "last");
  EXPECT_EQ(fields_of(r.frames[0])["sensor"]["model"], "HDL-32E");
  for (const auto& f : r.frames) {
    EXPECT_TRUE(has_warning(f, "partial_rotation"));
    EXPECT_FALSE(has_warning(f, "sensor_model_mismatch"));
    const RangeImage& im = image_of(f);
    ASSERT_EQ(im.rows(), 32);
    // The manual: beams every 4/3 deg from -30.67 to +10.67, row 0 the highest.
    for (int u = 0; u < 32; ++u)
      EXPECT_NEAR(im.geometry.row_elevation_deg[u], 10.67 - u * (41.34 / 31), 0.01);
  }
  // A column a firing: the 91 data packets' 12 firings each, 1092, all in columns of their own
  // (a column from each firing's own azimuth, over more columns than firings, put 9 of them in
  // a neighbour's). The second frame starts at the cut: its firings fill columns 0, 1, ... in
  // turn and the columns after them stay empty.
  int64_t present = 0;
  for (const auto& f : r.frames) present += fields_of(f)["completeness"]["columns_present"].get<int64_t>();
  EXPECT_EQ(present, 91 * 12);
  const RangeImage& second = image_of(r.frames[1]);
  const int used = fields_of(r.frames[1])["completeness"]["columns_present"].get<int>();
  auto column_filled = [&](int v) {
    for (int u = 0; u < second.rows(); ++u)
      if (second.range_at(u, v) > 0) return true;
    return false;
  };
  int filled_before = 0, filled_after = 0;
  for (int v = 0; v < second.cols(); ++v) (v < used ? filled_before : filled_after) += column_filled(v);
  EXPECT_EQ(filled_before, used);
  EXPECT_EQ(filled_after, 0);
}

TEST(VelodyneCapture, SummaryCountsTheWholeCapture) {
  const std::string pcap = test::data_path("velodyne_pcaps/hdl32e_partial.pcap");
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  auto source = open_frame_source(pcap, default_frame_setup());
  ASSERT_TRUE(source.ok());
  auto summary = (*source)->summary_json();
  ASSERT_TRUE(summary.ok()) << summary.error().message;
  const Json j = Json::parse(*summary);
  EXPECT_EQ(j["kind"], "velodyne-pcap");
  EXPECT_EQ(j["sensor"]["model"], "HDL-32E");
  EXPECT_EQ(j["frames"], 2);
  EXPECT_EQ(j["frames_with_warnings"], 2);
  // The data README: 91 data packets on 2368 and 9 position packets on 8308.
  EXPECT_EQ(j["datagrams_by_port"]["2368"], 91);
  EXPECT_EQ(j["datagrams_by_port"]["8308"], 9);
  // Reading the summary does not move the source.
  auto first = (*source)->next();
  ASSERT_TRUE(first && first->ok());
  EXPECT_EQ((**first).frame_index, 0);
}

// ---- Velodyne packets built from the manuals' layout -----------------------------------------

constexpr double kVlp16Block_us = 2 * 55.296;
constexpr double kHdl32Block_us = 46.08;

struct Built {
  std::vector<pcap::DatagramToWrite> datagrams;
};

// The distance count of laser `laser` in the firing `firing` (global), a function the test
// knows: decoded ranges are checked against it.
uint16_t distance_of(int laser, long firing, int which = 0) {
  return static_cast<uint16_t>(500 + 37 * laser + (firing % 50) * 3 + which * 211);
}
uint8_t reflectivity_of(int laser, long firing) {
  return static_cast<uint8_t>((laser * 7 + firing) % 256);
}

void put16(std::vector<uint8_t>& p, std::size_t at, uint16_t v) {
  p[at] = static_cast<uint8_t>(v);
  p[at + 1] = static_cast<uint8_t>(v >> 8);
}

// `packets` packets of a model with `lasers` per firing and `firings` per block, starting at
// azimuth 0 and turning `block_step` hundredths of a degree per used block; from packet
// `faster_from` on, `faster_step` per block (the rotation speed changed). `firing_azimuth`, if
// given, gets each firing's azimuth in hundredths.
std::vector<pcap::DatagramToWrite> velodyne_packets(int packets, int lasers, int firings,
                                                    int block_step, double block_us, uint8_t id,
                                                    uint8_t mode = 0x37, int faster_from = -1,
                                                    int faster_step = 0,
                                                    std::vector<long>* firing_azimuth = nullptr) {
  std::vector<pcap::DatagramToWrite> out;
  const bool dual = mode == 0x39;
  const int used = dual ? 6 : 12;
  long block_index = 0;
  long azimuth = 0;  // of the packet's first block, hundredths, unwrapped
  for (int k = 0; k < packets; ++k) {
    const int step = faster_from >= 0 && k >= faster_from ? faster_step : block_step;
    std::vector<uint8_t> p(1206, 0);
    for (int b = 0; b < 12; ++b) {
      const long used_block = block_index + (dual ? b / 2 : b);
      const long block_az = azimuth + (dual ? b / 2 : b) * step;
      const std::size_t at = static_cast<std::size_t>(b) * 100;
      p[at] = 0xff;
      p[at + 1] = 0xee;
      put16(p, at + 2, static_cast<uint16_t>(block_az % 36000));
      for (int f = 0; f < firings; ++f) {
        const long firing = used_block * firings + f;
        if (firing_azimuth && (!dual || b % 2 == 0)) firing_azimuth->push_back(block_az + f * step / firings);
        for (int l = 0; l < lasers; ++l) {
          const std::size_t ch = at + 4 + 3 * static_cast<std::size_t>(f * lasers + l);
          put16(p, ch, distance_of(l, firing, dual ? b % 2 : 0));
          p[ch + 2] = reflectivity_of(l, firing);
        }
      }
    }
    block_index += used;
    azimuth += used * step;
    const auto stamp = static_cast<uint32_t>(k * used * block_us);
    for (int i = 0; i < 4; ++i) p[1200 + i] = static_cast<uint8_t>(stamp >> (8 * i));
    p[1204] = mode;
    p[1205] = id;
    out.push_back({1700000000.0 + stamp * 1e-6, 2368, std::move(p)});
  }
  return out;
}

std::string write(const std::string& name, const std::vector<pcap::DatagramToWrite>& d) {
  const fs::path path = scratch(name);
  EXPECT_TRUE(pcap::write_udp_capture(path.string(), d).ok());
  return path.string();
}

// VLP-16 manual: laser l fires at -15 + l degrees (l even) or l degrees (l odd).
double vlp16_elevation(int l) { return l % 2 == 0 ? -15.0 + l : l; }

TEST(VelodyneCapture, Vlp16FullRotationsDecodeToTheBuiltPixels) {
  // 600 rpm: 0.4 deg per block, two firings of 0.2 deg; 75 packets per rotation.
  const auto packets = velodyne_packets(2 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22);
  const Read r = read_all(write("vlp16.pcap", packets));
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_EQ(r.frames.size(), 3u);
  const int firings_per_rotation = 1800;
  const int cols = (firings_per_rotation + 63) / 64 * 64;  // the default cell's 64 columns
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(k);
    const SourceFrame& f = r.frames[static_cast<std::size_t>(k)];
    EXPECT_TRUE(decoder_warnings(f).empty()) << decoder_warnings(f).front().message;
    const Json c = fields_of(f)["completeness"];
    EXPECT_EQ(c["columns_expected"], firings_per_rotation);
    EXPECT_EQ(c["columns_present"], firings_per_rotation);
    EXPECT_EQ(c["complete"], true);
    EXPECT_EQ(fields_of(f)["sensor"]["model"], "VLP-16");
    const RangeImage& im = image_of(f);
    ASSERT_EQ(im.rows(), 16);
    ASSERT_EQ(im.cols(), cols);
    long mismatches = 0;
    for (long i = 0; i < firings_per_rotation; ++i) {
      const long firing = k * firings_per_rotation + i;
      // A column a firing: firing i of the rotation in column i (the last 56 stay empty).
      const int col = static_cast<int>(i);
      for (int l = 0; l < 16; ++l) {
        const int row = static_cast<int>((15.0 - vlp16_elevation(l)) / 2.0);
        ASSERT_EQ(im.geometry.row_elevation_deg[row], vlp16_elevation(l));
        if (im.range_at(row, col) != static_cast<float>(distance_of(l, firing) * 0.002) ||
            im.intensity_at(row, col) != reflectivity_of(l, firing))
          ++mismatches;
      }
    }
    EXPECT_EQ(mismatches, 0);
  }
  EXPECT_EQ(fields_of(r.frames[2])["completeness"]["partial_rotation"], "last");
  EXPECT_NEAR(*r.frames[1].timestamp - *r.frames[0].timestamp, 75 * 12 * kVlp16Block_us * 1e-6, 1e-6);
}

TEST(VelodyneCapture, DroppedPacketIsCountedAndItsColumnsMissing) {
  auto packets = velodyne_packets(75 + 10, 16, 2, 40, kVlp16Block_us, 0x22);
  packets.erase(packets.begin() + 30);
  const Read r = read_all(write("vlp16_drop.pcap", packets));
  ASSERT_FALSE(r.error);
  ASSERT_GE(r.frames.size(), 1u);
  const Json c = fields_of(r.frames[0])["completeness"];
  EXPECT_EQ(c["gaps"]["missing_packets"], 1);
  EXPECT_EQ(c["columns_present"], 1800 - 24);
  EXPECT_TRUE(has_warning(r.frames[0], "missing_packets"));
}

TEST(VelodyneCapture, ProductIdThatDisagreesWithTheTimingFollowsTheTiming) {
  // HDL-32E timing (1808 packets/s), but the product-ID byte says VLP-16.
  const auto packets = velodyne_packets(120, 32, 1, 17, kHdl32Block_us, 0x22);
  const Read r = read_all(write("hdl32_as_vlp16.pcap", packets));
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_FALSE(r.frames.empty());
  EXPECT_EQ(image_of(r.frames[0]).rows(), 32);
  EXPECT_EQ(fields_of(r.frames[0])["sensor"]["model"], "HDL-32E");
  EXPECT_TRUE(has_warning(r.frames[0], "sensor_model_mismatch"));
  // --sensor decides.
  SourceOptions options;
  options.capture.sensor = "vlp16";
  const Read forced = read_all(write("hdl32_as_vlp16.pcap", packets), options);
  ASSERT_FALSE(forced.error);
  EXPECT_EQ(image_of(forced.frames[0]).rows(), 16);
  EXPECT_FALSE(has_warning(forced.frames[0], "sensor_model_mismatch"));
}

TEST(VelodyneCapture, Vlp32cLasersAreShiftedByTheirAzimuthOffsets) {
  // VLP-32C manual: 0.2 deg per block at 600 rpm; azimuth offsets of +-1.4 / +-4.2 deg.
  const double offsets[32] = {-1.4, 4.2, -1.4, 1.4, -1.4, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4,
                              1.4,  -4.2, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4, 4.2, -4.2, 1.4,
                              -1.4, 1.4, -1.4, 1.4, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4};
  const auto packets = velodyne_packets(160, 32, 1, 20, 55.296, 0x28);
  const Read r = read_all(write("vlp32c.pcap", packets));
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_GE(r.frames.size(), 1u);
  const RangeImage& im = image_of(r.frames[0]);
  ASSERT_EQ(im.rows(), 32);
  EXPECT_EQ(fields_of(r.frames[0])["completeness"]["columns_expected"], 1800);
  const int cols = im.cols();
  // Firing 900 (azimuth 180): laser 1 (elevation -1, rotCorrection +4.2) lands 21 columns
  // (firings of 0.2 deg) before it: a return lies at the block azimuth less its laser's
  // rotCorrection (VeloView).
  ASSERT_GE(cols, 1800);
  for (int l : {0, 1, 6, 29}) {
    const int col = 900 - static_cast<int>(std::lround(offsets[l] / 0.2));
    const auto& table = im.geometry.row_elevation_deg;
    const double el[32] = {-25.0,  -1.0,  -1.667, -15.639, -11.31, 0.0,   -0.667, -8.843,
                           -7.254, 0.333, -0.333, -6.148,  -5.333, 1.333, 0.667,  -4.0,
                           -4.667, 1.667, 1.0,    -3.667,  -3.333, 3.333, 2.333,  -2.667,
                           -3.0,   7.0,   4.667,  -2.333,  -2.0,   15.0,  10.333, -1.333};
    const int row = static_cast<int>(std::find(table.begin(), table.end(), el[l]) - table.begin());
    ASSERT_LT(row, 32);
    EXPECT_FLOAT_EQ(im.range_at(row, col), static_cast<float>(distance_of(l, 900) * 0.004)) << l;
  }
}

TEST(VelodyneCapture, DualReturnsPickTheAskedReturn) {
  const auto packets = velodyne_packets(100, 16, 2, 40, kVlp16Block_us, 0x22, 0x39);
  const std::string path = write("vlp16_dual.pcap", packets);
  for (auto [choice, which] : {std::pair{ReturnChoice::strongest, 1}, std::pair{ReturnChoice::last, 0},
                               std::pair{ReturnChoice::nearest, 0}}) {
    SourceOptions options;
    options.capture.return_choice = choice;
    const Read r = read_all(path, options);
    ASSERT_FALSE(r.error) << r.error->message;
    ASSERT_FALSE(r.frames.empty());
    const RangeImage& im = image_of(r.frames[0]);
    EXPECT_EQ(fields_of(r.frames[0])["sensor"]["model"], "VLP-16");
    // Firing 10 (azimuth 2 deg, column 10), laser 3 (elevation 3, row 6): block pair 5.
    const int col = 10;
    EXPECT_FLOAT_EQ(im.range_at(6, col), static_cast<float>(distance_of(3, 10, which) * 0.002));
  }
}

// A --return on a single-return stream has nothing to choose: the first frame says so (it
// was ignored without a word), the default says nothing, and the pixels are the one return.
TEST(VelodyneCapture, ReturnChoiceOnASingleReturnStreamIsAWarning) {
  const std::string strongest = write("vlp16_strongest.pcap", velodyne_packets(100, 16, 2, 40, kVlp16Block_us, 0x22));
  const std::string last = write("vlp16_last.pcap", velodyne_packets(100, 16, 2, 40, kVlp16Block_us, 0x22, 0x38));
  for (const auto& [path, mode] : {std::pair{strongest, "strongest return mode"}, std::pair{last, "last return mode"}}) {
    const Read plain = read_all(path);
    ASSERT_FALSE(plain.error) << plain.error->message;
    for (auto choice : {ReturnChoice::last, ReturnChoice::nearest}) {
      SourceOptions options;
      options.capture.return_choice = choice;
      const Read r = read_all(path, options);
      ASSERT_FALSE(r.error) << r.error->message;
      ASSERT_EQ(r.frames.size(), plain.frames.size());
      ASSERT_TRUE(has_warning(r.frames[0], "single_return"));
      for (const auto& w : r.frames[0].warnings)
        if (w.kind == "single_return") EXPECT_NE(w.message.find(mode), std::string::npos) << w.message;
      for (std::size_t i = 1; i < r.frames.size(); ++i) EXPECT_FALSE(has_warning(r.frames[i], "single_return"));
      EXPECT_EQ(image_of(r.frames[0]).range, image_of(plain.frames[0]).range);
    }
    for (const auto& f : plain.frames) EXPECT_FALSE(has_warning(f, "single_return"));
  }
  // Dual: no warning.
  SourceOptions options;
  options.capture.return_choice = ReturnChoice::last;
  const Read dual = read_all(write("vlp16_dual_w.pcap", velodyne_packets(100, 16, 2, 40, kVlp16Block_us, 0x22, 0x39)), options);
  ASSERT_FALSE(dual.error);
  for (const auto& f : dual.frames) EXPECT_FALSE(has_warning(f, "single_return"));
  // An Ouster profile of one return (LEGACY).
  const std::string legacy = ouster_dir() + "/OS-1-32-G_v2.1.1_1024x10.pcap";
  if (!fs::exists(legacy)) GTEST_SKIP() << "no " << legacy;
  const Read o = read_all(legacy, options);
  ASSERT_FALSE(o.error) << o.error->message;
  ASSERT_TRUE(has_warning(o.frames[0], "single_return"));
}

// HDL-64E: no product ID; upper (0xFFEE) and lower (0xFFDD) blocks of 32 lasers share each
// azimuth; the beam table and every correction come from the unit's db.xml. The lengths of the
// file are in cm; every correction here is non-zero and differs between lasers.
double hdl64_vert(int l) { return l % 2 == 0 ? -24.0 + 0.2 * l : 2.0 - 0.2 * l; }
double hdl64_rot(int l) { return l % 8 == 0 ? -2.0 : 0.0; }
double hdl64_dist_cm(int l) { return 110.0 + (l % 7) * 3; }
double hdl64_dist_x_cm(int l) { return hdl64_dist_cm(l) + 8 - l % 3; }
double hdl64_dist_y_cm(int l) { return hdl64_dist_cm(l) - 5 + l % 4; }
double hdl64_vert_offset_cm(int l) { return 20.0 - 0.2 * l; }
double hdl64_horiz_offset_cm(int l) { return l % 2 ? 2.6 : -2.6; }
double hdl64_focal_distance(int l) { return 1200.0 + 10 * l; }
double hdl64_focal_slope(int l) { return 1.2 + 0.01 * l; }
constexpr double kHdl64MinIntensity = 10, kHdl64MaxIntensity = 230;

fs::path write_hdl64_calibration() {
  const fs::path xml = scratch("db.xml");
  std::ofstream out(xml);
  out << "<?xml version=\"1.0\"?>\n<DB><distLSB_>0.2</distLSB_><points_><count>64</count>\n";
  for (int l = 0; l < 64; ++l)
    out << "<item><px><id_>" << l << "</id_><rotCorrection_>" << hdl64_rot(l)
        << "</rotCorrection_><vertCorrection_>" << hdl64_vert(l)
        << "</vertCorrection_><distCorrection_>" << hdl64_dist_cm(l)
        << "</distCorrection_><distCorrectionX_>" << hdl64_dist_x_cm(l)
        << "</distCorrectionX_><distCorrectionY_>" << hdl64_dist_y_cm(l)
        << "</distCorrectionY_><vertOffsetCorrection_>" << hdl64_vert_offset_cm(l)
        << "</vertOffsetCorrection_><horizOffsetCorrection_>" << hdl64_horiz_offset_cm(l)
        << "</horizOffsetCorrection_><focalDistance_>" << hdl64_focal_distance(l)
        << "</focalDistance_><focalSlope_>" << hdl64_focal_slope(l) << "</focalSlope_></px></item>\n";
  out << "</points_>";
  for (const char* tag : {"minIntensity_", "maxIntensity_"}) {
    out << "<" << tag << "><count>64</count><item_version>0</item_version>";
    for (int l = 0; l < 64; ++l)
      out << "<item>" << (tag[1] == 'i' ? kHdl64MinIntensity : kHdl64MaxIntensity) << "</item>";
    out << "</" << tag << ">";
  }
  out << "</DB>\n";
  return xml;
}

// The point of laser l's raw return at block azimuth az (degrees), from the HDL-64E S3 manual's
// calibration formulas as velodyne_pointcloud's RawData::unpack() has them, written out here:
// the distance correction interpolates between the near point's (distCorrectionX/Y at 2.4 m in
// x, 1.93 m in y) and the far point's (distCorrection at 25.04 m); the offsets move the laser
// off the axis; x forward, y left. Intensity: the focal compensation, clamped.
struct Hdl64Expected {
  double x, y, z, range, intensity;
};
Hdl64Expected hdl64_expected(int l, uint16_t raw, uint8_t refl, double az) {
  const double pi = std::acos(-1.0);
  const double measured = raw * 0.002;
  const double far = hdl64_dist_cm(l) / 100, near_x = hdl64_dist_x_cm(l) / 100,
               near_y = hdl64_dist_y_cm(l) / 100;
  const double w = hdl64_vert(l) * pi / 180, a = (az - hdl64_rot(l)) * pi / 180;
  const double vo = hdl64_vert_offset_cm(l) / 100, ho = hdl64_horiz_offset_cm(l) / 100;
  const double plane = (measured + far) * std::cos(w) - vo * std::sin(w);
  const double ax = std::fabs(plane * std::sin(a) - ho * std::cos(a));
  const double ay = std::fabs(plane * std::cos(a) + ho * std::sin(a));
  const double rx = measured + near_x + (far - near_x) * (ax - 2.4) / 22.64;
  const double ry = measured + near_y + (far - near_y) * (ay - 1.93) / 23.11;
  const double manual_x = (rx * std::cos(w) - vo * std::sin(w)) * std::sin(a) - ho * std::cos(a);
  const double manual_y = (ry * std::cos(w) - vo * std::sin(w)) * std::cos(a) + ho * std::sin(a);
  const double z = ry * std::sin(w) + vo * std::cos(w);
  const double f = 1 - hdl64_focal_distance(l) / 13100, n = 1 - raw / 65535.0;
  double intensity = refl + hdl64_focal_slope(l) * std::fabs(256 * f * f - 256 * n * n);
  intensity = std::min(std::max(intensity, kHdl64MinIntensity), kHdl64MaxIntensity);
  const double x = manual_y, y = -manual_x;
  return {x, y, z, std::sqrt(x * x + y * y + z * z), intensity};
}

// HDL-64E packets: `step` hundredths of a degree per firing; single return: 6 firings of an
// upper and a lower block; dual: 3 firings of 4 blocks (upper, lower strongest; upper, lower
// last) at one azimuth. `raw(l, firing, last)` gives a channel's distance count; the
// intensity is reflectivity_of(l, firing), +50 for the last return.
template <typename Raw>
std::vector<pcap::DatagramToWrite> hdl64_packets(int packets, int step, bool dual, Raw raw) {
  std::vector<pcap::DatagramToWrite> out;
  const int per_packet = dual ? 3 : 6;
  for (int k = 0; k < packets; ++k) {
    std::vector<uint8_t> p(1206, 0);
    for (int b = 0; b < 12; ++b) {
      const long firing = k * per_packet + b / (dual ? 4 : 2);
      const bool last = dual && b % 4 >= 2;
      const std::size_t at = static_cast<std::size_t>(b) * 100;
      p[at] = 0xff;
      p[at + 1] = b % 2 == 0 ? 0xee : 0xdd;
      put16(p, at + 2, static_cast<uint16_t>(firing * step % 36000));
      for (int ch = 0; ch < 32; ++ch) {
        const int l = ch + (b % 2) * 32;
        put16(p, at + 4 + 3 * ch, raw(l, firing, last));
        p[at + 6 + 3 * ch] = static_cast<uint8_t>(reflectivity_of(l, firing) + (last ? 50 : 0));
      }
    }
    p[1204] = 'H';  // a status type, not a return mode
    out.push_back({1.7e9 + k * per_packet * 48e-6, 2368, std::move(p)});
  }
  return out;
}

// The row of laser l: the one whose elevation is the laser's (the file holds 6 digits).
int hdl64_row(const RangeImage& im, int l) {
  const auto& table = im.geometry.row_elevation_deg;
  return static_cast<int>(std::find_if(table.begin(), table.end(),
                                       [&](double e) { return std::abs(e - hdl64_vert(l)) < 1e-6; }) -
                          table.begin());
}

// The column of laser l's return of firing `firing` (of the first rotation): the firing's
// index, less the laser's rotCorrection in firings (of 360 / firings degrees each).
int hdl64_col(int l, long firing, int firings) {
  const int col = static_cast<int>(firing) -
                  static_cast<int>(std::lround(hdl64_rot(l) / (360.0 / firings)));
  return col < 0 ? col + firings : col >= firings ? col - firings : col;
}

// Pixels of the firings in [20, firings - 20) (every 7th) that differ from the expected point
// of the return `chosen(l, firing)` gives as (raw, reflectivity).
template <typename Chosen>
long hdl64_mismatches(const RangeImage& im, int step, int firings, Chosen chosen) {
  long mismatches = 0;
  for (long firing = 20; firing < firings - 20; firing += 7) {
    const double az = static_cast<double>(firing * step) / 100.0;
    for (int l = 0; l < 64; ++l) {
      const int row = hdl64_row(im, l);
      if (row >= 64) return -1;  // a laser without its row
      const int col = hdl64_col(l, firing, firings);
      const auto [raw, refl] = chosen(l, firing);
      const Hdl64Expected want = hdl64_expected(l, raw, refl, az);
      if (std::abs(im.range_at(row, col) - want.range) > 2e-5 ||
          std::abs(im.intensity_at(row, col) - want.intensity) > 1e-4)
        ++mismatches;
    }
  }
  return mismatches;
}

TEST(VelodyneCapture, Hdl64eAppliesTheWholeCalibration) {
  const fs::path xml = write_hdl64_calibration();
  const int step = 17;  // hundredths of a degree per firing
  const auto packets = hdl64_packets(400, step, false, [](int l, long firing, bool) { return distance_of(l, firing); });
  const std::string path = write("hdl64e.pcap", packets);
  const Read none = read_all(path);
  ASSERT_TRUE(none.error);
  EXPECT_NE(none.error->message.find("--calibration"), std::string::npos) << none.error->message;

  SourceOptions options;
  options.capture.calibration = xml.string();
  const Read r = read_all(path, options);
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_GE(r.frames.size(), 1u);
  const SourceFrame& f = r.frames[0];
  EXPECT_EQ(fields_of(f)["sensor"]["model"], "HDL-64E");
  const RangeImage& im = image_of(f);
  ASSERT_EQ(im.rows(), 64);
  const int firings = static_cast<int>(std::lround(36000.0 / step));
  EXPECT_EQ(fields_of(f)["completeness"]["columns_expected"], firings);
  EXPECT_EQ(hdl64_mismatches(im, step, firings, [](int l, long firing) {
              return std::pair{distance_of(l, firing), reflectivity_of(l, firing)};
            }),
            0);
  // The corrections matter: without the offsets and the near-range terms the ranges differ by
  // centimetres, and the focal term lifts the intensities.
  const long firing = 176;  // azimuth 29.92
  const int row = hdl64_row(im, 5), col = hdl64_col(5, firing, firings);
  EXPECT_GT(std::abs(im.range_at(row, col) - (distance_of(5, firing) * 0.002 + hdl64_dist_cm(5) / 100)), 0.005);
  EXPECT_GT(im.intensity_at(row, col), reflectivity_of(5, firing));

  // The point itself, coordinate by coordinate.
  std::ifstream in(xml);
  auto cal = velodyne::parse_hdl64_calibration(std::string(std::istreambuf_iterator<char>(in), {}));
  ASSERT_TRUE(cal.ok()) << cal.error().message;
  ASSERT_EQ(cal->lasers.size(), 64u);
  for (int l : {0, 5, 31, 32, 63}) {
    for (double az : {0.0, 47.3, 135.0, 270.5}) {
      for (uint16_t raw : {uint16_t{600}, uint16_t{2500}, uint16_t{20000}}) {  // 1.2, 5, 40 m
        const auto got = velodyne::calibrated_point(cal->lasers[static_cast<std::size_t>(l)],
                                                    cal->distance_unit_m, raw, 77, az);
        const Hdl64Expected want = hdl64_expected(l, raw, 77, az);
        EXPECT_NEAR(got.x, want.x, 1e-9) << l << " " << az << " " << raw;
        EXPECT_NEAR(got.y, want.y, 1e-9) << l << " " << az << " " << raw;
        EXPECT_NEAR(got.z, want.z, 1e-9) << l << " " << az << " " << raw;
        EXPECT_NEAR(got.intensity, want.intensity, 1e-9) << l << " " << az << " " << raw;
      }
    }
  }
}

TEST(VelodyneCapture, Hdl64eDualReturnsPickTheAskedReturn) {
  const fs::path xml = write_hdl64_calibration();
  const int step = 17;
  // The strongest return is the nearer one for even lasers, the last for odd ones.
  const auto raw = [](int l, long firing, bool last) {
    return static_cast<uint16_t>(distance_of(l, firing) + (last ? 211 : (l % 2 ? 400 : 0)));
  };
  const std::string path = write("hdl64e_dual.pcap", hdl64_packets(800, step, true, raw));
  const int firings = static_cast<int>(std::lround(36000.0 / step));
  for (auto choice : {ReturnChoice::strongest, ReturnChoice::last, ReturnChoice::nearest}) {
    SCOPED_TRACE(static_cast<int>(choice));
    SourceOptions options;
    options.capture.calibration = xml.string();
    options.capture.return_choice = choice;
    const Read r = read_all(path, options);
    ASSERT_FALSE(r.error) << r.error->message;
    ASSERT_GE(r.frames.size(), 1u);
    const Json c = fields_of(r.frames[0])["completeness"];
    EXPECT_EQ(c["columns_expected"], firings);
    EXPECT_EQ(c["columns_present"], firings);
    EXPECT_TRUE(r.frames[0].warnings.empty()) << r.frames[0].warnings.front().message;
    EXPECT_EQ(hdl64_mismatches(image_of(r.frames[0]), step, firings, [&](int l, long firing) {
                bool last = choice == ReturnChoice::last;
                if (choice == ReturnChoice::nearest) last = raw(l, firing, true) < raw(l, firing, false);
                return std::pair{raw(l, firing, last),
                                 static_cast<uint8_t>(reflectivity_of(l, firing) + (last ? 50 : 0))};
              }),
              0);
  }
}

// 600 rpm, then 1200 rpm: a block turns 0.8 instead of 0.4 degrees, a rotation has 900 firings
// instead of 1800. The frame the change falls in is marked; the next ones are measured again.
TEST(VelodyneCapture, RotationSpeedChangeMeasuresTheColumnsAgain) {
  std::vector<long> azimuth;
  const auto packets = velodyne_packets(120 + 150, 16, 2, 40, kVlp16Block_us, 0x22, 0x37, 120, 80, &azimuth);
  const Read r = read_all(write("vlp16_faster.pcap", packets));
  ASSERT_FALSE(r.error) << r.error->message;
  ASSERT_EQ(r.frames.size(), 6u);  // 75 packets, 45 + 15, then 37.5 per rotation
  const auto cols = [&](std::size_t k) { return image_of(r.frames[k]).cols(); };
  const auto expected = [&](std::size_t k) { return fields_of(r.frames[k])["completeness"]["columns_expected"]; };
  EXPECT_TRUE(decoder_warnings(r.frames[0]).empty());
  EXPECT_EQ(cols(0), 1856);
  // The frame the change falls in: the old grid, marked.
  EXPECT_TRUE(has_warning(r.frames[1], "rotation_speed_change"));
  EXPECT_EQ(cols(1), 1856);
  EXPECT_EQ(expected(1), 1800);
  // The next: 900 firings in 960 columns (the default cell's 64 divide them), marked as new.
  EXPECT_TRUE(has_warning(r.frames[2], "rotation_speed_change"));
  EXPECT_NE(decoder_warnings(r.frames[2]).front().message.find("900 firings per rotation in 960 columns (was 1800 in 1856)"),
            std::string::npos)
      << decoder_warnings(r.frames[2]).front().message;
  for (std::size_t k = 2; k < 5; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(cols(k), 960);
    EXPECT_EQ(expected(k), 900);
    EXPECT_EQ(fields_of(r.frames[k])["completeness"]["columns_present"], 900);
    for (const auto& w : decoder_warnings(r.frames[k])) EXPECT_EQ(w.kind, k == 2 ? "rotation_speed_change" : "") << w.message;
    EXPECT_FALSE(has_warning(r.frames[k], "missing_packets"));
  }
  // Every firing of frame 3 in its column: firing i at azimuth[i].
  const RangeImage& im = image_of(r.frames[3]);
  long checked = 0, mismatches = 0;
  for (std::size_t i = 0; i < azimuth.size(); ++i) {
    if (azimuth[i] < 36000 * 3 || azimuth[i] >= 36000 * 4) continue;  // frame 3: the 4th turn
    const int col = static_cast<int>(azimuth[i] % 36000 / 40);  // firings of 0.4 deg
    for (int l = 0; l < 16; ++l) {
      const int row = static_cast<int>((15.0 - vlp16_elevation(l)) / 2.0);
      ++checked;
      if (im.range_at(row, col) != static_cast<float>(distance_of(l, static_cast<long>(i)) * 0.002)) ++mismatches;
    }
  }
  EXPECT_EQ(checked, 900 * 16);
  EXPECT_EQ(mismatches, 0);

  // Slower: 1200 then 600 rpm. The frame of the change keeps one of each two firings per
  // column; the next has 1800 columns' worth again.
  const Read slower = read_all(write("vlp16_slower.pcap", velodyne_packets(60 + 150, 16, 2, 80, kVlp16Block_us, 0x22, 0x37, 60, 40)));
  ASSERT_FALSE(slower.error) << slower.error->message;
  ASSERT_EQ(slower.frames.size(), 4u);
  EXPECT_TRUE(decoder_warnings(slower.frames[0]).empty());
  EXPECT_EQ(image_of(slower.frames[0]).cols(), 960);
  EXPECT_TRUE(has_warning(slower.frames[1], "rotation_speed_change"));
  const auto changed = decoder_warnings(slower.frames[2]);
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed.front().message,
            "the rotation speed changed: 1800 firings per rotation in 1856 columns (was 900 in 960)");
  EXPECT_EQ(image_of(slower.frames[2]).cols(), 1856);
  EXPECT_EQ(fields_of(slower.frames[2])["completeness"]["columns_present"], 1800);
}

// ---- Bad input ----------------------------------------------------------------------------

// ---- The setup against the capture's sensor ---------------------------------------------

Result<FrameSetup> setup_of(const std::string& sensor) {
  SetupRequest request;
  request.flags.sensor = sensor;
  return make_frame_setup(request);
}

TEST(CaptureSetup, PresetForModelNamesTheModelsPresets) {
  EXPECT_EQ(preset_for_model("velodyne", "HDL-32E"), "hdl32");
  EXPECT_EQ(preset_for_model("velodyne", "HDL-64E"), "hdl64");
  EXPECT_EQ(preset_for_model("velodyne", "VLP-16"), "vlp16");
  EXPECT_EQ(preset_for_model("velodyne", "VLP-32C"), "vlp32c");
  EXPECT_EQ(preset_for_model("ouster", "OS-1-128"), "os1-128");
  EXPECT_EQ(preset_for_model("ouster", "OS-0-128-U1"), "os0-128");
  EXPECT_EQ(preset_for_model("ouster", "OS-2-32-U0"), "os2-32");
  for (auto [vendor, model] : {std::pair{"velodyne", "VLS-128"}, std::pair{"ouster", "OS-1-16"},
                               std::pair{"ouster", "OS-3-128"}, std::pair{"ouster", "OSDome-128"},
                               std::pair{"ouster", "OS-1-128x"}, std::pair{"hesai", "Pandar64"},
                               std::pair{"ouster", "OS-1-99999999999"}, std::pair{"ouster", "OS-1-"}})
    EXPECT_EQ(preset_for_model(vendor, model), "") << vendor << " " << model;
}

TEST(CaptureSetup, AnotherPresetsSetupIsAWarningOnEveryFrameNamingTheSensorToGive) {
  // A VLP-16 capture: under the default (hdl64) setup every frame says so; under vlp16's, none.
  const std::string path = write("setup_vlp16.pcap", velodyne_packets(2 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22));
  const Read loose = read_all(path);
  ASSERT_FALSE(loose.error) << loose.error->message;
  ASSERT_EQ(loose.frames.size(), 3u);
  for (const SourceFrame& f : loose.frames) {
    ASSERT_TRUE(has_warning(f, "sensor_preset"));
    const std::string& m = f.warnings.back().message;
    EXPECT_NE(m.find("VLP-16"), std::string::npos) << m;
    EXPECT_NE(m.find("hdl64's (cells 4x64)"), std::string::npos) << m;
    EXPECT_NE(m.find("--sensor vlp16"), std::string::npos) << m;
  }
  auto vlp16 = setup_of("vlp16");
  ASSERT_TRUE(vlp16) << vlp16.error().message;
  auto source = open_frame_source(path, *vlp16);
  ASSERT_TRUE(source) << source.error().message;
  int frames = 0;
  while (auto f = (*source)->next()) {
    ASSERT_TRUE(*f) << f->error().message;
    EXPECT_FALSE(has_warning(**f, "sensor_preset"));
    ++frames;
  }
  EXPECT_EQ(frames, 3);
}

TEST(CaptureSetup, OusterCaptureUnderItsPresetHasNoSetupWarning) {
  const std::string pcap = ouster_dir() + "/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  SourceOptions options;
  options.capture.meta = ouster_dir() + "/OS-1-128_v2.3.0_1024x10.json";
  const Read loose = read_all(pcap, options);
  ASSERT_FALSE(loose.error) << loose.error->message;
  ASSERT_FALSE(loose.frames.empty());
  EXPECT_TRUE(has_warning(loose.frames[0], "sensor_preset"));
  EXPECT_NE(loose.frames[0].warnings.back().message.find("--sensor os1-128"), std::string::npos);
  auto os1 = setup_of("os1-128");
  ASSERT_TRUE(os1) << os1.error().message;
  auto source = open_frame_source(pcap, *os1, options);
  ASSERT_TRUE(source) << source.error().message;
  int frames = 0;
  while (auto f = (*source)->next()) {
    ASSERT_TRUE(*f) << f->error().message;
    EXPECT_TRUE((**f).warnings.empty()) << (**f).warnings.front().message;
    ++frames;
  }
  EXPECT_EQ(frames, 3);
}

TEST(CaptureErrors, EachBadInputIsOneLineNamingTheFile) {
  const fs::path corrupt = scratch("corrupt.pcap");
  std::ofstream(corrupt, std::ios::binary) << "this is not a capture at all, not even close";
  const Read a = read_all(corrupt.string());
  ASSERT_TRUE(a.error);
  EXPECT_NE(a.error->message.find("corrupt.pcap"), std::string::npos) << a.error->message;

  // Only position packets (port 8308).
  std::vector<pcap::DatagramToWrite> gps(3, {1.0, 8308, std::vector<uint8_t>(512, 0x24)});
  const Read b = read_all(write("gps_only.pcap", gps));
  ASSERT_TRUE(b.error);
  EXPECT_NE(b.error->message.find("no Velodyne or Ouster packets on port 2368; saw ports 8308 (3)"),
            std::string::npos)
      << b.error->message;

  const Read c = read_all(write("unknown_id.pcap", velodyne_packets(30, 16, 2, 40, kVlp16Block_us, 0x99)));
  ASSERT_TRUE(c.error);
  EXPECT_NE(c.error->message.find("unknown Velodyne product ID 0x99"), std::string::npos)
      << c.error->message;
  EXPECT_NE(c.error->message.find("unknown_id.pcap"), std::string::npos);
  // A header whose link type is corrupt (or one not read): said, not "no UDP over IPv4".
  const std::string linktype = write("linktype.pcap", velodyne_packets(30, 16, 2, 40, kVlp16Block_us, 0x22));
  {
    std::fstream f(linktype, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(20);
    const char dlt[4] = {static_cast<char>(0xe7), 0x03, 0, 0};  // 999, little-endian
    f.write(dlt, 4);
  }
  const Read d = read_all(linktype);
  ASSERT_TRUE(d.error);
  EXPECT_NE(d.error->message.find("linktype.pcap: no Velodyne or Ouster packets on port 2368; saw "
                                  "ports none (link type 999"),
            std::string::npos)
      << d.error->message;
  for (const Read* r : {&a, &b, &c, &d}) EXPECT_EQ(r->error->message.find('\n'), std::string::npos);
}


TEST(CaptureErrors, OusterCaptureWithoutMetadataSaysWhatIsMissing) {
  const std::string pcap = ouster_dir() + "/OS-1-32-G_v2.1.1_1024x10.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap;
  const fs::path alone = scratch("lonely_ouster.pcap");  // no .json beside it
  fs::copy_file(pcap, alone, fs::copy_options::overwrite_existing);
  const Read r = read_all(alone.string());
  ASSERT_TRUE(r.error);
  EXPECT_NE(r.error->message.find("saw ports 7502"), std::string::npos) << r.error->message;
  EXPECT_NE(r.error->message.find("--meta"), std::string::npos) << r.error->message;
}

// ---- The CLI: one record per frame, resume by frame_index, render --frame -----------------

std::vector<Json> lines(const std::string& text) {
  std::vector<Json> out;
  std::size_t a = 0;
  while (a < text.size()) {
    const std::size_t b = text.find('\n', a);
    const std::string line = text.substr(a, b == std::string::npos ? std::string::npos : b - a);
    if (!line.empty()) out.push_back(Json::parse(line));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

TEST(CaptureCli, ScoreGivesOneRecordPerFrameAndGoesOnPastABadCapture) {
  const auto packets = velodyne_packets(2 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22);
  const std::string good = write("cli_vlp16.pcap", packets);
  const fs::path bad = scratch("cli_bad.pcap");
  std::ofstream(bad, std::ios::binary) << "not a capture";
  const auto r = test::run_cli("score --backend cpu " + bad.string() + " " + good);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto records = lines(r.out);
  ASSERT_EQ(records.size(), 4u) << r.out;
  EXPECT_EQ(records[0]["status"], "error");
  EXPECT_NE(records[0]["error"].get<std::string>().find("cli_bad.pcap"), std::string::npos);
  for (int k = 0; k < 3; ++k) {
    const Json& rec = records[static_cast<std::size_t>(k + 1)];
    EXPECT_EQ(rec["status"], "ok");
    EXPECT_EQ(rec["frame_index"], k);
    EXPECT_TRUE(rec["timestamp"].is_number());
    EXPECT_EQ(rec["sensor"]["model"], "VLP-16");
    EXPECT_EQ(rec["grid"]["rows"], 4);  // 16 beams in cells of 4 rows
    EXPECT_TRUE(rec["warnings"].is_array());
  }
  EXPECT_EQ(records[3]["completeness"]["partial_rotation"], "last");
  EXPECT_EQ(records[3]["warnings"][0]["kind"], "partial_rotation");
  // One line on stderr for the bad capture.
  EXPECT_NE(r.err.find("cli_bad.pcap"), std::string::npos);
}

TEST(CaptureCli, ScanResumesByFrameIndex) {
  const auto packets = velodyne_packets(2 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22);
  const fs::path dir = scratch("scan_dir");
  fs::create_directories(dir);
  ASSERT_TRUE(pcap::write_udp_capture((dir / "a.pcap").string(), packets).ok());
  const fs::path out = scratch("scan_out.jsonl");
  fs::remove(out);
  const auto first = test::run_cli("scan --backend cpu --output " + out.string() + " " + dir.string());
  ASSERT_EQ(first.exit_code, 0) << first.err;
  // The progress counts the capture's frames, not the one input.
  EXPECT_NE(first.err.find("lidarq: scan: 3 frames of 1 inputs in "), std::string::npos) << first.err;
  std::string text;
  {
    std::ifstream in(out);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto all = lines(text);
  ASSERT_EQ(all.size(), 3u);
  // Keep the first record only, then resume: frames 1 and 2 come back, frame 0 is not redone.
  std::ofstream(out, std::ios::trunc) << text.substr(0, text.find('\n') + 1);
  const auto resumed = test::run_cli("scan --backend cpu --resume --output " + out.string() + " " + dir.string());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  std::ifstream in(out);
  const auto after = lines(std::string(std::istreambuf_iterator<char>(in), {}));
  ASSERT_EQ(after.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(after[static_cast<std::size_t>(k)]["frame_index"], k);
    EXPECT_EQ(after[static_cast<std::size_t>(k)]["score"], all[static_cast<std::size_t>(k)]["score"]);
  }
}

TEST(CaptureCli, Vlp32cPresetAndAutodetectionGiveTheSameRecords) {
  const std::string path = write("cli_vlp32c.pcap", velodyne_packets(2 * 150 + 10, 32, 1, 20, 55.296, 0x28));
  const auto autodetected = test::run_cli("score --backend cpu " + path);
  const auto preset = test::run_cli("score --backend cpu --sensor vlp32c " + path);
  ASSERT_EQ(autodetected.exit_code, 0) << autodetected.err;
  ASSERT_EQ(preset.exit_code, 0) << preset.err;
  auto a = lines(autodetected.out), b = lines(preset.out);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), a.size());
  EXPECT_EQ(b[0]["setup"]["sensor"], "vlp32c");
  EXPECT_EQ(b[0]["setup"]["rows"], 32);
  for (std::size_t k = 0; k < a.size(); ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(b[k]["sensor"]["model"], "VLP-32C");
    EXPECT_EQ(b[k]["grid"]["rows"], 8);  // 32 beams in the preset's cells of 4 rows
    // The same record but for the setup it names (and the warning that it is not the
    // capture's sensor's): the image is the capture's own either way.
    ASSERT_TRUE(a[k]["warnings"].is_array());
    ASSERT_FALSE(a[k]["warnings"].empty());
    EXPECT_EQ(a[k]["warnings"].back()["kind"], "sensor_preset");
    EXPECT_NE(a[k]["warnings"].back()["message"].get<std::string>().find("--sensor vlp32c"),
              std::string::npos);
    a[k]["warnings"].erase(a[k]["warnings"].size() - 1);
    a[k].erase("setup");
    b[k].erase("setup");
    EXPECT_EQ(a[k], b[k]);
  }
}

TEST(CaptureCli, RenderDrawsFrameKAndRefusesOnePastTheEnd) {
  const auto packets = velodyne_packets(2 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22);
  const std::string path = write("render_vlp16.pcap", packets);
  const fs::path png = scratch("frame1.png");
  const auto ok = test::run_cli("render --backend cpu --frame 1 --out " + png.string() + " " + path);
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_TRUE(fs::exists(png));
  const auto past = test::run_cli("render --backend cpu --frame 3 --out " + png.string() + " " + path);
  EXPECT_EQ(past.exit_code, 1);
  EXPECT_NE(past.err.find("has 3 frames"), std::string::npos) << past.err;
}

// ---- Reading into one frame (next_into, pop_into) -------------------------------------------

// Everything a SourceFrame carries, compared field by field (the record fields as JSON).
void expect_same_frame(const SourceFrame& a, const SourceFrame& b) {
  EXPECT_EQ(a.frame_index, b.frame_index);
  EXPECT_EQ(a.timestamp, b.timestamp);
  EXPECT_EQ(fields_of(a), fields_of(b));
  ASSERT_EQ(a.warnings.size(), b.warnings.size());
  for (std::size_t k = 0; k < a.warnings.size(); ++k) {
    EXPECT_EQ(a.warnings[k].kind, b.warnings[k].kind);
    EXPECT_EQ(a.warnings[k].message, b.warnings[k].message);
  }
  const RangeImage& x = image_of(a);
  const RangeImage& y = image_of(b);
  EXPECT_EQ(x.rows(), y.rows());
  EXPECT_EQ(x.cols(), y.cols());
  EXPECT_EQ(x.geometry.row_elevation_deg, y.geometry.row_elevation_deg);
  EXPECT_TRUE(x.range == y.range);
  EXPECT_TRUE(x.intensity == y.intensity);
}

// next() frame by frame, and next_into one SourceFrame that the source recycles: the same
// frames, for captures whose grid changes (a rotation speed change), with packets missing
// (warnings on some frames only) and cut short.
void expect_next_into_reads_as_next(const std::string& path, SourceOptions options = {}) {
  const Read all = read_all(path, options);
  ASSERT_FALSE(all.error) << all.error->message;
  ASSERT_GE(all.frames.size(), 2u);
  auto source = open_frame_source(path, default_frame_setup(), options);
  ASSERT_TRUE(source) << source.error().message;
  SourceFrame into;
  std::size_t k = 0;
  while (true) {
    auto got = (*source)->next_into(into);
    ASSERT_TRUE(got) << got.error().message;
    if (!*got) break;
    ASSERT_LT(k, all.frames.size());
    SCOPED_TRACE(k);
    expect_same_frame(into, all.frames[k++]);
  }
  EXPECT_EQ(k, all.frames.size());
}

TEST(CaptureRecycling, NextIntoGivesTheFramesNextGives) {
  {
    SCOPED_TRACE("speed change");
    expect_next_into_reads_as_next(write("recycle_faster.pcap",
        velodyne_packets(120 + 150, 16, 2, 40, kVlp16Block_us, 0x22, 0x37, 120, 80)));
  }
  {
    SCOPED_TRACE("slower");
    expect_next_into_reads_as_next(write("recycle_slower.pcap",
        velodyne_packets(60 + 150, 16, 2, 80, kVlp16Block_us, 0x22, 0x37, 60, 40)));
  }
  {
    SCOPED_TRACE("dropped packets");
    auto packets = velodyne_packets(4 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22);
    packets.erase(packets.begin() + 160);
    packets.erase(packets.begin() + 30);
    expect_next_into_reads_as_next(write("recycle_drop.pcap", packets));
  }
  const std::string pcap = ouster_dir() + "/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  if (!fs::exists(pcap)) GTEST_SKIP() << "no " << pcap << " (the built Velodyne captures passed)";
  SCOPED_TRACE("ouster");
  expect_next_into_reads_as_next(pcap);
}

// Operator new calls while `read` runs.
template <class F>
uint64_t allocations_in(F&& read) {
  const uint64_t before = bench::allocation_count();
  read();
  return bench::allocation_count() - before;
}

TEST(CaptureRecycling, SteadyFramesAllocateNothing) {
  // Twelve rotations of a VLP-16 under its preset: after the first frames have grown the
  // buffers, reading the rest (decoding their packets, the record fields, the image swapped in)
  // allocates nothing. (A frame with a warning, such as another preset's setup, allocates its
  // message.)
  const std::string path = write("recycle_steady.pcap", velodyne_packets(12 * 75 + 10, 16, 2, 40, kVlp16Block_us, 0x22));
  const auto setup = setup_of("vlp16");
  ASSERT_TRUE(setup) << setup.error().message;
  auto source = open_frame_source(path, *setup);
  ASSERT_TRUE(source) << source.error().message;
  SourceFrame into;
  for (int k = 0; k < 3; ++k) ASSERT_TRUE((*source)->next_into(into).value());
  int frames = 0;
  const uint64_t steady = allocations_in([&] {  // the whole rotations 3..11
    for (; frames < 9; ++frames) ASSERT_TRUE((*source)->next_into(into).value());
  });
  EXPECT_EQ(steady, 0u) << "over " << frames << " frames";
  EXPECT_TRUE(into.warnings.empty());
  // Then the capture's last, partial rotation (its warning's message is new memory).
  ASSERT_TRUE((*source)->next_into(into).value());
  EXPECT_EQ(fields_of(into)["completeness"]["partial_rotation"], "last");
  EXPECT_FALSE((*source)->next_into(into).value());

  // The live stream, datagram by datagram: the same once its frames are taken with pop_into.
  auto live = PacketStream::open({}, *setup);
  ASSERT_TRUE(live) << live.error().message;
  const auto packets = velodyne_packets(12 * 75, 16, 2, 40, kVlp16Block_us, 0x22);
  SourceFrame popped;
  int taken = 0;
  std::size_t i = 0;
  for (; i < packets.size() && taken < 3; ++i) {
    ASSERT_TRUE((*live)->add(packets[i].payload, packets[i].time));
    while ((*live)->pop_into(popped)) ++taken;
  }
  int later = 0;
  const uint64_t live_steady = allocations_in([&] {
    for (; i < packets.size(); ++i) {
      (void)(*live)->add(packets[i].payload, packets[i].time);
      while ((*live)->pop_into(popped)) ++later;
    }
  });
  EXPECT_GE(later, 7);
  EXPECT_EQ(live_steady, 0u) << "over " << later << " live frames";
  EXPECT_EQ(popped.frame_index, taken + later - 1);
}

}  // namespace
}  // namespace lidarq
