// The input checks (warnings), --intensity-field, --extrinsic and the trouble map: each wrong
// input of issue 13 warns, and the clean real frames of ../shared/data do not.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/beam_rows.hpp"
#include "lidarq/extrinsic.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/input_checks.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/plot.hpp"
#include "lidarq/projector.hpp"
#include "lidarq/trouble_map.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using test::data_path;
using test::fixture;

const char* kNuscenes = "nuscenes_hdl32/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin";

FrameSetup setup_of(std::vector<std::pair<std::string, std::string>> options) {
  SetupRequest r;
  for (const auto& [name, value] : options) EXPECT_TRUE(set_option(r.flags, name, value)) << name;
  auto s = make_frame_setup(r);
  EXPECT_TRUE(s) << s.error().message;
  return s ? *s : FrameSetup{};
}

std::vector<std::string> kinds_of(const std::string& path, const FrameSetup& setup) {
  auto f = load_frame(path, setup);
  EXPECT_TRUE(f) << f.error().message;
  std::vector<std::string> kinds;
  if (f)
    for (const auto& w : f->warnings) kinds.push_back(w.kind);
  return kinds;
}

bool has(const std::vector<std::string>& kinds, const std::string& kind) {
  return std::find(kinds.begin(), kinds.end(), kind) != kinds.end();
}

PointCloud cloud_of(const std::string& path, const FrameSetup& setup = default_frame_setup()) {
  auto f = read_frame(path, setup);
  EXPECT_TRUE(f) << f.error().message;
  return f ? std::get<PointCloud>(*f) : PointCloud{};
}

TEST(InputChecks, CleanRealFramesUnderTheirPresetsWarnNothing) {
  LIDARQ_REQUIRE_DATA();
  const std::pair<const char*, const char*> frames[] = {
      {"kitti_hdl64/000000.bin", "hdl64"},        {"kitti_fov_crop/000008.bin", "hdl64"},
      {kNuscenes, "hdl32"},                       {"wads_snow_sample/sample.bin", "wads"},
      {"radiate_fog_hdl32/velo_lidar/000018.csv", "hdl32"}};
  for (const auto& [file, sensor] : frames) {
    SCOPED_TRACE(file);
    EXPECT_EQ(kinds_of(data_path(file), setup_of({{"sensor", sensor}})), std::vector<std::string>{});
  }
}

TEST(InputChecks, WrongPresetAndTooFineGridWarn) {
  LIDARQ_REQUIRE_DATA();
  const std::string kitti = data_path("kitti_hdl64/000000.bin");
  // hdl32 on an HDL-64E frame: two or three beams share each row.
  EXPECT_EQ(kinds_of(kitti, setup_of({{"sensor", "hdl32"}})),
            std::vector<std::string>{"ring_elevation_spread"});
  EXPECT_EQ(kinds_of(data_path("wads_snow_sample/sample.bin"), setup_of({{"sensor", "hdl64"}})),
            std::vector<std::string>{"ring_elevation_spread"});
  // 4096 columns on a sensor with about 2000 firings a turn.
  EXPECT_EQ(kinds_of(kitti, setup_of({{"cols", "4096"}, {"sensor", "hdl64"}})),
            std::vector<std::string>{"grid_finer_than_sensor"});
  // 4096 x 4096 (the case): rows and columns both finer than the sensor, one finding
  // naming both; not "several beams share each row", which is the opposite mistake.
  FrameSetup fine = setup_of({{"rows", "4096"}, {"cols", "4096"}});
  EXPECT_EQ(kinds_of(kitti, fine), std::vector<std::string>{"grid_finer_than_sensor"});
  auto f = load_frame(kitti, fine);
  ASSERT_TRUE(f);
  ASSERT_EQ(f->warnings.size(), 1u);
  EXPECT_NE(f->warnings[0].message.find("4096 image rows"), std::string::npos) << f->warnings[0].message;
  EXPECT_NE(f->warnings[0].message.find("4096 image columns"), std::string::npos) << f->warnings[0].message;
  // 128 rows for RADIATE's 32 beams: most rows between the lowest and highest beam are empty.
  const std::string fog = data_path("radiate_fog_hdl32/velo_lidar/000018.csv");
  const FrameSetup hdl32_128 = setup_of({{"sensor", "hdl32"}, {"rows", "128"}});
  EXPECT_EQ(kinds_of(fog, hdl32_128), std::vector<std::string>{"grid_finer_than_sensor"});
  const BeamStats rows128 = measure_beams(cloud_of(fog), hdl32_128.geometry);
  EXPECT_LT(rows128.rows_with_points, rows128.rows_spanned / 2);
  const BeamStats b = measure_beams(cloud_of(kitti), default_frame_setup().geometry);
  EXPECT_EQ(b.rows_with_points, 64);
  EXPECT_EQ(b.rows_spanned, 64);
  EXPECT_NEAR(b.returns_per_beam, 2022, 40);
  EXPECT_LT(b.row_elevation_step, 0.05);
}

// The streaming path (FrameReader) measures the beams from where its Projector put the points
// instead of computing every angle and row again; its answers are those of measure_beams on
// the cloud alone (only points within 1e-4 degrees of a row edge can differ), on every real
// frame, right preset or wrong, and on the grid too fine for the sensor.
TEST(InputChecks, BeamsMeasuredFromTheProjectionsLandingMatchTheirOwnMeasure) {
  LIDARQ_REQUIRE_DATA();
  const std::pair<const char*, std::vector<std::pair<std::string, std::string>>> cases[] = {
      {"kitti_hdl64/000000.bin", {{"sensor", "hdl64"}}},
      {"kitti_hdl64/000003.bin", {{"sensor", "hdl32"}}},
      {"kitti_hdl64/000005.bin", {{"sensor", "hdl64"}, {"cols", "4096"}}},
      {"kitti_fov_crop/000008.bin", {{"sensor", "hdl64"}}},
      {kNuscenes, {{"sensor", "hdl32"}}},
      {"wads_snow_sample/sample.bin", {{"sensor", "wads"}}},
      {"wads_snow_sample/sample.bin", {{"sensor", "hdl64"}}},
      {"radiate_fog_hdl32/velo_lidar/000018.csv", {{"sensor", "hdl32"}}}};
  Projector projector(1);
  for (const auto& [file, options] : cases) {
    SCOPED_TRACE(std::string(file) + " " + options.front().second);
    const FrameSetup setup = setup_of(options);
    PointCloud cloud = cloud_of(data_path(file), setup);
    cloud.ring.clear();  // rows from elevation, as the landing's must be
    RangeImage image;
    ProjectionStats stats;
    ASSERT_TRUE(projector.project(cloud, setup.geometry, nullptr, image, &stats));
    const PointLanding landing = projector.last_landing();
    ASSERT_EQ(landing.code.size(), cloud.size());
    const BeamStats own = measure_beams(cloud, setup.geometry);
    const BeamStats landed = measure_beams(cloud, setup.geometry, &landing);
    EXPECT_EQ(landed.rows_measured, own.rows_measured);
    EXPECT_GE(own.rows_measured, 8);
    EXPECT_NEAR(landed.returns_per_beam, own.returns_per_beam, 2e-3 * own.returns_per_beam);
    EXPECT_NEAR(landed.row_elevation_step, own.row_elevation_step, 0.01);
    std::vector<std::string> own_kinds, landed_kinds;
    for (const auto& w : check_cloud(cloud, setup, stats)) own_kinds.push_back(w.kind);
    for (const auto& w : check_cloud(cloud, setup, stats, &landing)) landed_kinds.push_back(w.kind);
    EXPECT_EQ(landed_kinds, own_kinds);
  }
  // A landing of another frame (another size) is not used: the cloud's own measure is.
  const FrameSetup hdl64 = setup_of({{"sensor", "hdl64"}});
  const PointCloud other = cloud_of(data_path("kitti_hdl64/000001.bin"), hdl64);
  const PointLanding stale = projector.last_landing();
  ASSERT_NE(stale.code.size(), other.size());
  const BeamStats a = measure_beams(other, hdl64.geometry);
  const BeamStats b = measure_beams(other, hdl64.geometry, &stale);
  EXPECT_EQ(a.returns_per_beam, b.returns_per_beam);
  EXPECT_EQ(a.row_elevation_step, b.row_elevation_step);
}

void expect_same(const BeamStats& a, const BeamStats& b) {
  EXPECT_EQ(a.row_elevation_step, b.row_elevation_step);
  EXPECT_EQ(a.returns_per_beam, b.returns_per_beam);
  EXPECT_EQ(a.origin_offset_m, b.origin_offset_m);
  EXPECT_EQ(a.rows_measured, b.rows_measured);
  EXPECT_EQ(a.rows_spanned, b.rows_spanned);
  EXPECT_EQ(a.rows_with_points, b.rows_with_points);
  EXPECT_EQ(a.rings_measured, b.rings_measured);
}

// measure_beams with a landing gathers the points of the rows the thread's last frame measured
// in the pass that counts the rows. Its answers are those of a thread that never measured a
// frame, exactly: when the guess is right, when another field of view measures other rows,
// when a denser frame overflows the room kept for a row, and when the grid changes.
TEST(InputChecks, BeamsMeasuredInOnePassFromLastFramesRowsAreTheFreshMeasure) {
  LIDARQ_REQUIRE_DATA();
  struct Case {
    const char* file;
    const char* sensor;
    int every;  // keep every k-th point
    bool guessed;  // whether the one-pass path is taken after the case before
  };
  const Case cases[] = {{"kitti_hdl64/000000.bin", "hdl64", 1, false},
                        {"kitti_hdl64/000001.bin", "hdl64", 1, true},
                        {"kitti_hdl64/000002.bin", "hdl64", 1, true},
                        {"kitti_fov_crop/000008.bin", "hdl64", 1, false},  // other rows
                        {"kitti_hdl64/000003.bin", "hdl64", 1, false},
                        {"kitti_hdl64/000004.bin", "hdl64", 4, true},  // same rows, sparser
                        {"kitti_hdl64/000005.bin", "hdl64", 1, false},  // rows overflow
                        {"kitti_hdl64/000005.bin", "hdl32", 1, false},  // another grid
                        {"kitti_hdl64/000000.bin", "hdl32", 1, true},
                        {kNuscenes, "hdl32", 1, false}};
  Projector projector(1);
  for (const Case& k : cases) {
    SCOPED_TRACE(std::string(k.file) + " " + k.sensor + " every " + std::to_string(k.every));
    const FrameSetup setup = setup_of({{"sensor", k.sensor}});
    const PointCloud all = cloud_of(data_path(k.file), setup);
    PointCloud cloud;
    for (std::size_t i = 0; i < all.size(); i += static_cast<std::size_t>(k.every)) {
      cloud.x.push_back(all.x[i]);
      cloud.y.push_back(all.y[i]);
      cloud.z.push_back(all.z[i]);
      cloud.intensity.push_back(all.intensity[i]);
    }
    RangeImage image;
    ASSERT_TRUE(projector.project(cloud, setup.geometry, nullptr, image));
    const PointLanding landing = projector.last_landing();
    BeamStats fresh;
    std::thread([&] { fresh = measure_beams(cloud, setup.geometry, &landing); }).join();
    const uint64_t taken = detail::measured_row_guesses_taken();
    const BeamStats got = measure_beams(cloud, setup.geometry, &landing);
    EXPECT_EQ(detail::measured_row_guesses_taken() - taken, k.guessed ? 1u : 0u);
    expect_same(got, fresh);
    EXPECT_GE(got.rows_measured, 8);
    // Again: now the guess is this frame's own rows.
    expect_same(measure_beams(cloud, setup.geometry, &landing), fresh);
    EXPECT_EQ(detail::measured_row_guesses_taken() - taken, k.guessed ? 2u : 1u);
  }
}

TEST(InputChecks, BinFilesOfAnotherLayoutWarn) {
  LIDARQ_REQUIRE_DATA();
  // KITTI saved as float64, read as float32.
  const PointCloud kitti = cloud_of(data_path("kitti_hdl64/000000.bin"));
  const std::string f64 = fixture("float64.bin");
  {
    std::ofstream out(f64, std::ios::binary);
    for (std::size_t i = 0; i < kitti.size(); ++i)
      for (double v : {double(kitti.x[i]), double(kitti.y[i]), double(kitti.z[i]), double(kitti.intensity[i])})
        out.write(reinterpret_cast<const char*>(&v), sizeof v);
  }
  const auto k64 = kinds_of(f64, default_frame_setup());
  EXPECT_TRUE(has(k64, "bin_layout"));
  EXPECT_TRUE(has(k64, "out_of_fov"));
  // nuScenes' 5 floats a point, renamed .bin (34,688 points: 20 x 34,688 is a multiple of 16).
  const std::string five = fixture("nuscenes.bin");
  {
    std::ifstream in(data_path(kNuscenes), std::ios::binary);
    std::ofstream out(five, std::ios::binary);
    out << in.rdbuf();
  }
  EXPECT_TRUE(has(kinds_of(five, setup_of({{"sensor", "hdl32"}})), "bin_layout"));
}

TEST(InputChecks, PointsBelowTheSensorOriginWarnAndExtrinsicMovesThemBack) {
  LIDARQ_REQUIRE_DATA();
  PointCloud cloud = cloud_of(data_path("radiate_fog_hdl32/velo_lidar/000018.csv"));
  ASSERT_TRUE(cloud.has_ring());
  FrameSetup hdl32 = setup_of({{"sensor", "hdl32"}});
  EXPECT_NEAR(measure_beams(cloud, hdl32.geometry).origin_offset_m, 0.0, 0.01);
  for (float& z : cloud.z) z += 0.19f;  // stored in a frame 0.19 m below the optical centre
  const BeamStats moved = measure_beams(cloud, hdl32.geometry);
  EXPECT_NEAR(moved.origin_offset_m, 0.19, 0.01);
  auto f = frame_image(cloud, hdl32);
  ASSERT_TRUE(f);
  ASSERT_FALSE(f->warnings.empty());
  EXPECT_EQ(f->warnings.back().kind, "ring_elevation_spread");
  EXPECT_NE(f->warnings.back().message.find("0.19 m below"), std::string::npos) << f->warnings.back().message;
  // The sensor's pose in that frame puts the points back.
  FrameSetup fixed = setup_of({{"sensor", "hdl32"}, {"extrinsic", "0 0 0.19 0 0 0"}});
  auto g = frame_image(cloud, fixed);
  ASSERT_TRUE(g);
  EXPECT_TRUE(g->warnings.empty()) << g->warnings.front().message;
}

TEST(InputChecks, MissingOrConstantIntensityWarnsAndFailsWithTheMultiplier) {
  PointCloud c;
  for (int i = 0; i < 400; ++i) c.push_back(10.0f * std::cos(i * 0.0157f), 10.0f * std::sin(i * 0.0157f), -1.0f, 0.0f);
  const std::string csv = fixture("xyz.csv");
  {
    std::ofstream out(csv);
    for (std::size_t i = 0; i < c.size(); ++i) out << c.x[i] << ',' << c.y[i] << ',' << c.z[i] << '\n';
  }
  auto xyz = read_csv(csv);
  ASSERT_TRUE(xyz) << xyz.error().message;
  EXPECT_FALSE(xyz->has_intensity_field);
  EXPECT_EQ(kinds_of(csv, default_frame_setup()), std::vector<std::string>{"no_intensity"});
  auto on = load_frame(csv, setup_of({{"gamma-ref", "0.3"}}));
  ASSERT_FALSE(on);
  EXPECT_NE(on.error().message.find("no intensity field"), std::string::npos) << on.error().message;
  // A constant intensity: a warning without the multiplier, an error with it.
  EXPECT_EQ(check_cloud(c, default_frame_setup(), {}).front().kind, "constant_intensity");
  EXPECT_FALSE(check_intensity(c, setup_of({{"gamma-ref", "0.3"}})));
  EXPECT_TRUE(check_intensity(c, setup_of({{"gamma-ref", "0.3"}, {"intensity-field", "i"}})));
}

std::string pcd_with(const std::string& fields, const std::string& name) {
  // FIELDS x y z <fields...>, one point 1 2 3 then the values 10, 20, ...
  std::string types, sizes, counts, values;
  const int n = 4 + static_cast<int>(std::count(fields.begin(), fields.end(), ' '));
  for (int k = 0; k < n; ++k) {
    types += " F";
    sizes += " 4";
    counts += " 1";
  }
  for (int k = 3; k < n; ++k) values += " " + std::to_string(10 * (k - 2));
  const std::string path = fixture(name);
  std::ofstream(path) << "FIELDS x y z " << fields << "\nSIZE" << sizes << "\nTYPE" << types
                      << "\nCOUNT" << counts << "\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3"
                      << values << "\n";
  return path;
}

TEST(IntensityField, CommonNamesAreReadAndNamedOnesChosen) {
  auto cc = read_pcd(pcd_with("scalar_Intensity", "cc.pcd"));
  ASSERT_TRUE(cc) << cc.error().message;
  EXPECT_TRUE(cc->has_intensity_field);
  EXPECT_EQ(cc->intensity[0], 10.0f);
  // Ouster's fields: intensity is preferred, --intensity-field picks another.
  const std::string ouster = pcd_with("reflectivity intensity ambient", "ouster.pcd");
  EXPECT_EQ(read_pcd(ouster)->intensity[0], 20.0f);
  EXPECT_EQ(read_pcd(ouster, "reflectivity")->intensity[0], 10.0f);
  EXPECT_EQ(read_pcd(ouster, "ambient")->intensity[0], 30.0f);
  auto missing = read_pcd(ouster, "signal");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("no field 'signal' (--intensity-field)"), std::string::npos)
      << missing.error().message;
  // A coordinate named as the intensity: the error says what the field is, not that it is
  // missing from a list that holds it.
  auto coordinate = read_pcd(ouster, "z");
  ASSERT_FALSE(coordinate);
  EXPECT_NE(coordinate.error().message.find("field 'z' is read as z"), std::string::npos)
      << coordinate.error().message;
  auto none = read_pcd(pcd_with("normal_x", "xyz.pcd"));
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_intensity_field);
  EXPECT_EQ(none->intensity[0], 0.0f);
  // The setup option reaches the reader and the record's setup.
  const FrameSetup s = setup_of({{"intensity-field", "ambient"}});
  EXPECT_EQ(std::get<PointCloud>(*read_frame(ouster, s)).intensity[0], 30.0f);
  EXPECT_NE(to_json(s).find("\"intensity_field\":\"ambient\""), std::string::npos);
  EXPECT_EQ(frame_setup_from_json(to_json(s))->intensity_field, "ambient");
}

TEST(Extrinsic, PoseAndMatrixAgreeAndMovePointsIntoTheSensorFrame) {
  auto pose = parse_extrinsic("1 2 0.5 0 0 90");
  ASSERT_TRUE(pose);
  auto matrix = parse_extrinsic("0,-1,0,1, 1,0,0,2, 0,0,1,0.5, 0,0,0,1");
  ASSERT_TRUE(matrix);
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(pose->matrix[i], matrix->matrix[i], 1e-12) << i;
  EXPECT_FALSE(parse_extrinsic("1 2 3"));
  EXPECT_FALSE(parse_extrinsic("2 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1"));  // not a rotation
  EXPECT_EQ(parse_extrinsic(to_text(*pose)), pose);
  // The sensor sits at (1, 2, 0.5) facing +y: a point 3 m ahead of it is at (1, 5, 0.5).
  PointCloud c;
  c.push_back(1, 5, 0.5f, 7);
  const PointCloud s = to_sensor_frame(c, *pose);
  EXPECT_NEAR(s.x[0], 3, 1e-6);
  EXPECT_NEAR(s.y[0], 0, 1e-6);
  EXPECT_NEAR(s.z[0], 0, 1e-6);
  EXPECT_EQ(s.intensity[0], 7);
  const FrameSetup setup = setup_of({{"extrinsic", "1 2 0.5 0 0 90"}});
  ASSERT_TRUE(setup.extrinsic);
  EXPECT_EQ(frame_setup_from_json(to_json(setup))->extrinsic, setup.extrinsic);
}

TEST(InputChecks, TheCliListsWarningsInEveryRecordAndPrintsEachKindOnce) {
  const std::string csv = fixture("cli_xyz.csv");
  {
    std::ofstream out(csv);
    for (int i = 0; i < 2000; ++i) out << 10 * std::cos(i * 0.00314) << ',' << 10 * std::sin(i * 0.00314) << ",-1\n";
  }
  const auto r = test::run_cli("score " + csv + " " + csv);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::size_t records = 0, listed = 0;
  for (std::size_t p = 0; (p = r.out.find("\"source\"", p)) != std::string::npos; ++p) ++records;
  for (std::size_t p = 0; (p = r.out.find("\"kind\":\"no_intensity\"", p)) != std::string::npos; ++p) ++listed;
  EXPECT_EQ(records, 2u);
  EXPECT_EQ(listed, 2u);
  EXPECT_NE(r.out.find("\"trouble\":{"), std::string::npos);
  std::size_t lines = 0;
  for (std::size_t p = 0; (p = r.err.find("[no_intensity; once per run]", p)) != std::string::npos; ++p) ++lines;
  EXPECT_EQ(lines, 1u) << r.err;
}

TEST(Timeline, GapsAtFramesWithoutAScoreAndMarksBelowTheThreshold) {
  LIDARQ_REQUIRE_DATA();
  const std::string dir = test::temp_dir() + "/timeline_seq";
  std::filesystem::create_directories(dir);
  for (int i : {18, 20, 21}) {
    const std::string name = "0000" + std::to_string(i) + ".csv";
    std::filesystem::copy_file(data_path("radiate_fog_hdl32/velo_lidar/" + name), dir + "/" + name,
                               std::filesystem::copy_options::overwrite_existing);
  }
  std::ofstream(dir + "/000019.csv") << "x,y,z,intensity\n";  // a header, no points: no returns
  const std::string svg = dir + "/t.svg";
  // 0.6 lies between the fog frames' scores (0.55, 0.63, 0.62): one frame below it.
  const auto r = test::run_cli("scan " + dir + " --sensor hdl32 --backend cpu --threshold 0.6 --output " +
                               dir + "/out.jsonl --timeline " + svg);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(svg);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t p = 0; (p = text.find(what, p)) != std::string::npos; ++p) ++n;
    return n;
  };
  // Frame 18 alone before the gap (a marker), 20-21 a line; one red marker below 0.6.
  EXPECT_EQ(count("class=\"series\""), 1u) << text;
  EXPECT_EQ(count("class=\"marker\""), 2u) << text;
  // The marker and its legend entry, the threshold line and its label.
  EXPECT_EQ(count("#d62728"), 4u) << text;
}

TEST(Render, TermHeatmapColoursEachCellByItsIntensityWeightedTerm) {
  LIDARQ_REQUIRE_DATA();
  const std::string frame = data_path("kitti_hdl64/000000.bin");
  const std::string png = fixture("term.png");
  const std::string common = " --sensor hdl64 --gamma-ref 0.3 --backend reference ";
  const auto r = test::run_cli("render " + frame + common + "--color term --scale 1 --out " + png);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto cells = test::run_cli("score --cells" + common + frame);
  ASSERT_EQ(cells.exit_code, 0) << cells.err;
  const auto rec = nlohmann::json::parse(cells.out);
  auto im = plot::read_png(png);
  ASSERT_TRUE(im) << im.error().message;
  const int H = rec["grid"]["cols"], a = rec["grid"]["cell_rows"], b = rec["grid"]["cell_cols"];
  const int header = 52;
  int checked = 0;
  for (int i = 4 * H; i < 12 * H; i += 3) {  // pixel (a/2, b/2) of cell i, when it has a return
    const auto& m = rec["cells"]["moran"][i];
    if (m.is_null()) continue;
    const double term = combine(m.get<double>(), rec["cells"]["multiplier"][i].get<double>(),
                                IntensityMode::directional);
    const plot::Rgb want = plot::colormap(plot::Colormap::viridis, (term + 1) / 2);
    const plot::Rgb got = im->at((i % H) * b + b / 2, header + (i / H) * a + a / 2);
    if (got.r == 0 && got.g == 0 && got.b == 0) continue;  // that pixel has no return
    if (term < 0.2) continue;                               // an outlined cell
    EXPECT_EQ(got.r, want.r) << i;
    EXPECT_EQ(got.g, want.g) << i;
    EXPECT_EQ(got.b, want.b) << i;
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

// A 4 x 64 image of 4 x 8 cells over azimuths 157.5 .. -202.5: cell column k is centred on
// 135 - 45 k degrees, sector 4 - k (mod 8), one cell column per sector.
TEST(TroubleMap, LowCellsAndBlockedSectorsAreLocated) {
  ImageGeometry g;
  g.rows = 4;
  g.cols = 64;
  g.el_max_deg = -4;  // every row in the ground band
  g.el_min_deg = -12;
  g.az_max_deg = 157.5;
  g.az_min_deg = -202.5;
  RangeImage image = RangeImage::empty(g);
  for (auto& r : image.range) r = 5;
  FrameScore f;
  f.grid = {1, 8, 4, 8};
  f.n.assign(8, 32);
  f.moran.assign(8, 0.7);
  f.multiplier.assign(8, 1.0);
  const MetricConfig config;
  for (int k : {0, 1, 2}) f.moran[k] = 0.05;  // sectors 4, 3, 2
  TroubleMap m = trouble_map(f, image, config);
  EXPECT_EQ(m.occupied_cells, 8);
  EXPECT_EQ(m.low_cells, 3);
  EXPECT_EQ(m.low_by_sector[1], 1.0);
  EXPECT_EQ(m.low_by_sector[0], 0.0);
  EXPECT_EQ(trouble_phrase(m), "rain-like scatter in sectors 2-4, ground band");
  // No returns behind the sensor (cell column 7, -180 degrees: sector 5).
  for (int u = 0; u < 4; ++u)
    for (int v = 56; v < 64; ++v) image.range[u * 64 + v] = 0;
  f.moran.assign(8, 0.7);
  m = trouble_map(f, image, config);
  EXPECT_EQ(m.no_return_by_sector[4], 1.0);
  EXPECT_EQ(m.no_return_by_sector[0], 0.0);
  EXPECT_EQ(trouble_phrase(m), "no returns in sector 5 (blocked window?)");
}

// The phrase of a map given by hand: runs of sectors (a run stops at sector 8, so 8 and 1 are
// two), every sector, both findings joined; trouble_phrase_into writes the same text into a
// string it empties first, keeping its capacity.
TEST(TroubleMap, PhrasesListSectorRunsAndPhraseIntoReusesTheString) {
  TroubleMap m;
  m.occupied_cells = 100;  // no low cell overall: a sector stands out at a share of 0.3
  const std::array<double, 3> quiet_bands = {0.0, 0.0, 0.0};
  auto map = [&](std::array<int, kSectors> low, std::array<int, kSectors> blocked) {
    for (int s = 0; s < kSectors; ++s) {
      m.low_by_sector[s] = low[s] ? 0.5 : 0.0;
      m.no_return_by_sector[s] = blocked[s] ? 1.0 : 0.0;
    }
    m.low_by_band = quiet_bands;
    return m;
  };
  EXPECT_EQ(trouble_phrase(map({1, 0, 0, 0, 1, 1, 0, 1}, {})),
            "rain-like scatter in sectors 5-6, 8, 1");
  EXPECT_EQ(trouble_phrase(map({1, 1, 1, 1, 1, 1, 1, 1}, {})), "rain-like scatter in all sectors");
  EXPECT_EQ(trouble_phrase(map({}, {0, 0, 1, 0, 0, 0, 0, 0})), "no returns in sector 3 (blocked window?)");
  EXPECT_EQ(trouble_phrase(map({}, {1, 1, 1, 1, 1, 1, 1, 1})), "");  // all dark: no sector stands out
  TroubleMap both = map({0, 1, 1, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0, 1, 0});
  both.low_by_band = {0.0, 0.6, 0.0};
  const std::string want = "rain-like scatter in sectors 2-3, horizon band; no returns in sector 7 (blocked window?)";
  EXPECT_EQ(trouble_phrase(both), want);
  std::string into = "an earlier phrase, longer than this one's start";
  into.reserve(200);
  const char* memory = into.data();
  trouble_phrase_into(both, into);
  EXPECT_EQ(into, want);
  EXPECT_EQ(into.data(), memory);
  trouble_phrase_into(map({}, {}), into);
  EXPECT_EQ(into, "");
}

// Cells taller than the horizon band (16 rows of an OS-1-128, ~5.7 degrees): no cell row's
// mean lies within +-2 degrees, and the cell rows whose rows reach into it are the horizon.
TEST(TroubleMap, CellsTallerThanTheHorizonBandStillGiveItARow) {
  const FrameSetup os = setup_of({{"sensor", "os1-128"}});
  const ImageGeometry& g = os.geometry;
  RangeImage image = RangeImage::empty(g);
  for (auto& r : image.range) r = 5;
  const int cell_rows = 16, cell_cols = g.cols / 8;
  FrameScore f;
  f.grid = {g.rows / cell_rows, 8, cell_rows, cell_cols};
  const std::size_t cells = static_cast<std::size_t>(f.grid.rows * f.grid.cols);
  f.n.assign(cells, 100);
  f.moran.assign(cells, 0.7);
  f.multiplier.assign(cells, 1.0);
  // The cell rows with a row within +-2 degrees, found independently of trouble_map: low.
  int reaching = 0;
  for (int cu = 0; cu < f.grid.rows; ++cu) {
    bool in = false;
    for (int r = 0; r < cell_rows; ++r) in |= std::abs(g.row_angle(cu * cell_rows + r)) <= 2.0;
    if (!in) continue;
    ++reaching;
    for (int cv = 0; cv < 8; ++cv) f.moran[static_cast<std::size_t>(cu * 8 + cv)] = 0.05;
  }
  ASSERT_GE(reaching, 1);
  const TroubleMap m = trouble_map(f, image, MetricConfig{});
  EXPECT_EQ(m.low_by_band[static_cast<int>(Band::horizon)], 1.0);
  EXPECT_EQ(m.low_by_band[static_cast<int>(Band::ground)], 0.0);
  EXPECT_EQ(m.low_by_band[static_cast<int>(Band::sky)], 0.0);
  // On the finer KITTI grid the centres decide as before: 4-row cells, some within +-2.
  const FrameSetup hdl64 = setup_of({{"sensor", "hdl64"}});
  FrameScore k;
  k.grid = {16, 8, 4, hdl64.geometry.cols / 8};
  k.n.assign(128, 100);
  k.moran.assign(128, 0.7);
  k.multiplier.assign(128, 1.0);
  RangeImage kitti = RangeImage::empty(hdl64.geometry);
  for (auto& r : kitti.range) r = 5;
  const TroubleMap n = trouble_map(k, kitti, MetricConfig{});
  EXPECT_EQ(n.low_by_band[static_cast<int>(Band::horizon)], 0.0);  // occupied, not NaN
}

}  // namespace
}  // namespace lidarq
