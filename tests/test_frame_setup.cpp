// The frame setup (lidarq/frame_setup.hpp): one built-in default (the hdl64 preset, its cell
// included), the precedence flag > config file > preset > default at every level, custom
// beams, the option table shared by command lines, config files and keyword arguments, the
// setup's JSON (every record's "setup") and its round trip, and frames under a setup.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using test::fixture;
using nlohmann::json;

FrameSetup make(const SetupRequest& request) {
  auto s = make_frame_setup(request);
  EXPECT_TRUE(s) << s.error().message;
  return s ? *s : FrameSetup{};
}

SetupRequest flags(std::initializer_list<std::pair<const char*, const char*>> options) {
  SetupRequest r;
  for (const auto& [name, value] : options) {
    auto ok = set_option(r.flags, name, value);
    EXPECT_TRUE(ok) << name << ": " << ok.error().message;
  }
  return r;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string path = fixture(name);
  std::ofstream(path) << text;
  return path;
}

std::string error_of(const SetupRequest& request) {
  auto s = make_frame_setup(request);
  EXPECT_FALSE(s) << "accepted";
  return s ? std::string() : s.error().message;
}

TEST(FrameSetup, TheOneDefaultIsTheHdl64PresetWithItsCell) {
  const FrameSetup none = make({});
  const FrameSetup named = make(flags({{"sensor", "hdl64"}}));
  EXPECT_EQ(to_json(none), to_json(named));
  EXPECT_EQ(to_json(default_frame_setup()), to_json(none));
  auto preset = sensor_preset("hdl64");
  ASSERT_TRUE(preset);
  EXPECT_EQ(none.sensor, "hdl64");
  EXPECT_EQ(none.beams, "preset");
  EXPECT_EQ(none.geometry.rows, preset->geometry.rows);
  EXPECT_EQ(none.geometry.cols, preset->geometry.cols);
  EXPECT_EQ(none.geometry.row_elevation_deg, preset->geometry.row_elevation_deg);
  EXPECT_EQ(none.metric.cell_rows, preset->cell_rows);
  EXPECT_EQ(none.metric.cell_cols, preset->cell_cols);
  EXPECT_EQ(none.cell(), (CellSize{4, 64}));  // the evaluation's choice for the HDL-64E
  EXPECT_EQ(none.rows_from, RowsFrom::elevation);
  EXPECT_FALSE(none.rings);
  EXPECT_FALSE(none.metric.gamma_ref);
  EXPECT_EQ(none.intensity_max, preset->intensity_max);
  EXPECT_TRUE(none.read.pcd_bin_is_xyzir);
  EXPECT_EQ(none.read.image_geometry.rows, none.geometry.rows);
}

TEST(FrameSetup, EachLevelOfThePrecedence) {
  // Preset over default: the sensor's geometry and cell.
  const FrameSetup hdl32 = make(flags({{"sensor", "hdl32"}}));
  EXPECT_EQ(hdl32.sensor, "hdl32");
  EXPECT_EQ(hdl32.geometry.rows, 32);
  EXPECT_EQ(hdl32.cell(), (CellSize{4, 128}));

  // Config file over preset, and over the default (its sensor is used when no flag names one).
  SetupRequest config;
  config.config_file = write("precedence.toml",
                             "sensor = \"hdl32\"\ncell = \"2x64\"\ngamma-ref = 10\ncols = 512\n");
  const FrameSetup from_file = make(config);
  EXPECT_EQ(from_file.sensor, "hdl32");
  EXPECT_EQ(from_file.cell(), (CellSize{2, 64}));
  EXPECT_EQ(from_file.metric.gamma_ref, 10.0);
  EXPECT_EQ(from_file.geometry.cols, 512);
  EXPECT_EQ(from_file.metric.k, 1.0);  // neither flag nor file nor preset: the default

  // Flags over the config file, key by key; what the flags leave unset still comes from it.
  SetupRequest both = flags({{"cell", "8x64"}, {"sensor", "vlp16"}});
  both.config_file = config.config_file;
  const FrameSetup flagged = make(both);
  EXPECT_EQ(flagged.sensor, "vlp16");
  EXPECT_EQ(flagged.geometry.rows, 16);
  EXPECT_EQ(flagged.cell(), (CellSize{8, 64}));
  EXPECT_EQ(flagged.metric.gamma_ref, 10.0);
  EXPECT_EQ(flagged.geometry.cols, 512);

  // A flag over the preset: the rest of the preset stays.
  const FrameSetup cols = make(flags({{"sensor", "hdl32"}, {"fov-up", "5"}}));
  EXPECT_EQ(cols.geometry.el_max_deg, 5.0);
  EXPECT_EQ(cols.geometry.el_min_deg, hdl32.geometry.el_min_deg);
  EXPECT_EQ(cols.cell(), hdl32.cell());

  // requested_options: the flags over the file, nothing from a preset or default.
  auto requested = requested_options(both);
  ASSERT_TRUE(requested);
  EXPECT_EQ(requested->sensor, "vlp16");
  EXPECT_EQ(requested->gamma_ref, 10.0);
  EXPECT_FALSE(requested->k);
}

TEST(FrameSetup, CustomBeams) {
  // Without a sensor, rows (or a vertical field of view) are uniform rows of one's own grid.
  const FrameSetup rows = make(flags({{"rows", "32"}}));
  EXPECT_EQ(rows.sensor, "custom");
  EXPECT_EQ(rows.beams, "uniform");
  EXPECT_TRUE(rows.geometry.row_elevation_deg.empty());
  EXPECT_EQ(rows.geometry.rows, 32);
  EXPECT_EQ(rows.cell(), default_frame_setup().cell());  // the rest from the default
  EXPECT_EQ(rows.intensity_max, 0.0);
  // Rows from rings of a custom sensor: Velodyne's convention.
  const FrameSetup ring = make(flags({{"rows", "32"}, {"rows-from", "ring"}}));
  ASSERT_TRUE(ring.rings);
  EXPECT_EQ(ring.rings->ring_to_row.front(), 31);

  // An elevation table: rows follow its beams, the field of view half a spacing past them.
  const std::string table = write("beams.txt", "# test\n2\n-2\n0\n-4\n");
  const FrameSetup beams = make(flags({{"elevations", table.c_str()}}));
  EXPECT_EQ(beams.sensor, "custom");
  EXPECT_EQ(beams.beams, "table");
  EXPECT_EQ(beams.elevations_file, table);
  EXPECT_EQ(beams.geometry.rows, 4);
  EXPECT_EQ(beams.geometry.row_elevation_deg, (std::vector<double>{2, 0, -2, -4}));
  EXPECT_DOUBLE_EQ(beams.geometry.el_max_deg, 3.0);
  EXPECT_DOUBLE_EQ(beams.geometry.el_min_deg, -5.0);

  EXPECT_NE(error_of(flags({{"elevations", table.c_str()}, {"rows", "5"}})).find("conflicts"),
            std::string::npos);
  EXPECT_NE(error_of(flags({{"elevations", table.c_str()}, {"sensor", "hdl32"}})).find("choose one"),
            std::string::npos);
  // A preset's beam table has one row per beam.
  EXPECT_NE(error_of(flags({{"sensor", "hdl64"}, {"rows", "32"}})).find("conflicts with sensor hdl64"),
            std::string::npos);
  EXPECT_NE(error_of(flags({{"sensor", "wads"}, {"rows-from", "ring"}})).find("no known ring"),
            std::string::npos);
  EXPECT_NE(error_of(flags({{"sensor", "hdl99"}})).find("unknown sensor 'hdl99'"),
            std::string::npos);
  EXPECT_NE(error_of(flags({{"cell", "0x64"}})).find("cell"), std::string::npos);
}

TEST(FrameSetup, OneOptionTableForFlagsFilesAndKeywords) {
  SetupOptions o;
  EXPECT_TRUE(set_option(o, "gamma-ref", "12.5"));
  EXPECT_TRUE(set_option(o, "cell", "4X32"));
  EXPECT_TRUE(set_option(o, "labels", "true"));
  EXPECT_TRUE(set_option(o, "fields", "xyzir"));
  EXPECT_EQ(o.gamma_ref, 12.5);
  EXPECT_EQ(o.cell, (CellSize{4, 32}));
  EXPECT_EQ(o.labels, true);
  for (auto [name, bad, says] : {std::tuple{"cell", "8x", "cell '8x' is not AxB"},
                                 {"rows", "6.5", "rows '6.5' is not an integer"},
                                 {"k", "lots", "k 'lots' is not a number"},
                                 {"rows-from", "beam", "rows-from 'beam' is not elevation or ring"},
                                 {"colour", "red", "unknown setup option 'colour'"}}) {
    auto ok = set_option(o, name, bad);
    ASSERT_FALSE(ok) << name;
    EXPECT_NE(ok.error().message.find(says), std::string::npos) << ok.error().message;
  }
  // Written back as text, every value reads back the same.
  SetupOptions all;
  for (const auto& [name, value] :
       {std::pair{"sensor", "os1-64"}, {"rows", "64"}, {"cols", "1024"}, {"fov-up", "0.1"},
        {"fov-down", "-1e-3"}, {"az-min", "-90"}, {"az-max", "90"}, {"rows-from", "ring"},
        {"labels", "false"}, {"fields", "xyzi"}, {"cell", "8x32"}, {"weights", "uniform"},
        {"gamma-ref", "0.3"}, {"k", "2"}, {"empty-cells", "zero"}, {"intensity", "paper"},
        {"intensity-field", "reflectivity"}, {"extrinsic", "0.1 -0.2 1.9 1 -2 90"}})
    ASSERT_TRUE(set_option(all, name, value)) << name;
  const auto texts = option_texts(all);
  EXPECT_EQ(texts.size(), setup_option_names().size() - 1);  // all but elevations
  SetupOptions again;
  for (const auto& [name, text] : texts) ASSERT_TRUE(set_option(again, name, text)) << name;
  EXPECT_EQ(option_texts(again), texts);
  EXPECT_EQ(again.fov_down, -1e-3);
}

TEST(FrameSetup, ConfigFileKeysAndErrors) {
  SetupRequest r;
  r.config_file = write("keys.json", R"({"sensor": "hdl32", "backend": "cpu"})");
  // A key that is not a setup option is the caller's, or an error naming file and key.
  std::string e = error_of(r);
  EXPECT_NE(e.find(r.config_file), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'backend'"), std::string::npos) << e;
  r.caller_keys = {"backend"};
  EXPECT_EQ(make(r).sensor, "hdl32");
  r.config_file = write("bad.toml", "cell = \"8\"\n");
  e = error_of(r);
  EXPECT_NE(e.find(r.config_file + ": cell '8' is not AxB"), std::string::npos) << e;
  r.config_file = write("bad.ini", "cell = 8x64\n");
  EXPECT_NE(error_of(r).find("must end .toml or .json"), std::string::npos);
  r.config_file = write("broken.toml", "cell = \n");
  EXPECT_NE(error_of(r).find("line 1"), std::string::npos);
}

TEST(FrameSetup, JsonSaysEverySettingAndReadsBack) {
  const FrameSetup s = make(flags({{"sensor", "hdl32"}, {"gamma-ref", "7.5"}, {"k", "0.5"},
                                   {"rows-from", "ring"}, {"fields", "xyzir"}}));
  const json j = json::parse(to_json(s));
  auto preset = sensor_preset("hdl32");
  ASSERT_TRUE(preset);
  json want = json::parse(R"({"sensor": "hdl32", "beams": "uniform", "rows": 32, "cols": 1024,
      "fov_up": 0, "fov_down": 0, "az_min": -180.0, "az_max": 180.0, "cell": "4x128",
      "weights": "inverse-square", "intensity": "directional", "gamma_ref": 7.5, "k": 0.5,
      "empty_cells": "skip", "rows_from": "ring", "fields": "xyzir"})");
  want["fov_up"] = preset->geometry.el_max_deg;
  want["fov_down"] = preset->geometry.el_min_deg;
  EXPECT_EQ(j, want) << j.dump();
  EXPECT_EQ(j.size(), want.size());
  EXPECT_EQ(json::parse(to_json(default_frame_setup()))["gamma_ref"], nullptr);
  EXPECT_EQ(json::parse(to_json(default_frame_setup()))["fields"], "auto");

  const std::string table = write("beams3.txt", "1\n0\n-1.5\n");
  for (const SetupRequest& r :
       {SetupRequest{}, flags({{"sensor", "hdl32"}, {"gamma-ref", "7.5"}, {"rows-from", "ring"}}),
        flags({{"rows", "40"}, {"fov-up", "10"}, {"cell", "8x32"}, {"intensity", "paper"}}),
        flags({{"elevations", table.c_str()}, {"cell", "1x64"}, {"empty-cells", "zero"}}),
        flags({{"sensor", "os1-64"}, {"cols", "512"}, {"az-min", "-45"}, {"az-max", "45"}})}) {
    const FrameSetup made = make(r);
    auto back = frame_setup_from_json(to_json(made));
    ASSERT_TRUE(back) << back.error().message << " " << to_json(made);
    EXPECT_EQ(to_json(*back), to_json(made));
    EXPECT_EQ(back->geometry.row_elevation_deg, made.geometry.row_elevation_deg);
    EXPECT_EQ(back->rings.has_value(), made.rings.has_value());
  }
  auto bad = frame_setup_from_json(R"({"sensor": "hdl64"})");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("beams"), std::string::npos) << bad.error().message;
}

TEST(FrameSetup, FramesUnderASetup) {
  const FrameSetup s = make(flags({{"rows", "8"}, {"cols", "128"}, {"cell", "4x64"}}));
  PointCloud cloud;
  for (int i = 0; i < 100; ++i) cloud.push_back(10.0f, 0.1f * static_cast<float>(i), -1.0f, 0.5f);
  auto frame = frame_image(cloud, s);
  ASSERT_TRUE(frame) << frame.error().message;
  EXPECT_TRUE(frame->projected);
  EXPECT_EQ(frame->image.rows(), 8);
  EXPECT_EQ(frame->stats.points_in, 100u);
  // A range image brings its size; the cells must divide it.
  ImageGeometry small = s.geometry;
  small.rows = 6;
  auto refused = frame_image(RangeImage::empty(small), s);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("cell size 4x64"), std::string::npos)
      << refused.error().message;
  small.rows = 4;
  EXPECT_TRUE(frame_image(RangeImage::empty(small), s));
  // A .npy image of the sensor's beam count takes its beam angles; another size spreads its
  // rows uniformly over the field of view (so `score x.npy` and `--sensor hdl64` agree).
  const FrameSetup& d = default_frame_setup();
  ImageGeometry full = d.geometry;
  full.row_elevation_deg.clear();
  const std::string npy64 = fixture("setup64.npy"), npy16 = fixture("setup16.npy");
  ASSERT_TRUE(write_npy(npy64, RangeImage::empty(full)));
  full.rows = 16;
  ASSERT_TRUE(write_npy(npy16, RangeImage::empty(full)));
  auto beams = load_frame(npy64, d);
  ASSERT_TRUE(beams) << beams.error().message;
  EXPECT_FALSE(beams->projected);
  EXPECT_EQ(beams->image.geometry.row_elevation_deg, d.geometry.row_elevation_deg);
  auto uniform = load_frame(npy16, d);
  ASSERT_TRUE(uniform) << uniform.error().message;
  EXPECT_TRUE(uniform->image.geometry.row_elevation_deg.empty());
  EXPECT_EQ(uniform->image.geometry.el_max_deg, d.geometry.el_max_deg);
  // Rows from rings need a ring per point.
  const FrameSetup ring = make(flags({{"rows", "8"}, {"cols", "128"}, {"rows-from", "ring"}}));
  EXPECT_FALSE(frame_image(cloud, ring));
}

}  // namespace
}  // namespace lidarq
