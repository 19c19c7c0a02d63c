// Calibrate, then judge, as a user runs them on the real RADIATE sequence: calibrate's
// thresholds are the right order statistics of its own frames' scores, the config it writes
// makes score and scan give each record its verdict by the documented rule, scan's summary
// counts the levels, the replay prints levels with its state changes, and too few frames for
// a rate is an error that writes nothing.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support/test_env.hpp"

namespace lidarq {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string scratch(const std::string& name) { return test::temp_dir() + "/" + name; }
const char* kSetup = " --sensor hdl32 --rows-from ring ";

std::string fog_frames() {
  std::string s;
  for (const auto& e : fs::directory_iterator(test::data_path("radiate_fog_hdl32/velo_lidar")))
    if (e.path().extension() == ".csv") s += q(e.path().string()) + " ";
  return s;
}

std::vector<json> lines(const std::string& text) {
  std::vector<json> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(json::parse(line));
  return out;
}

// Calibrates on the 21 fog frames (as if nominal) at rates 0.05 and 0.1; returns calibrate's
// JSON and writes the config to `config`.
json calibrate(const std::string& config) {
  auto r = test::run_cli(std::string("calibrate") + kSetup + "--fpr 0.1,0.05 --json --out " +
                         q(config) + " " + fog_frames());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return json::parse(r.out);
}

TEST(CliVerdicts, CalibrateThresholdsAreOrderStatisticsAndScoreJudgesByThem) {
  LIDARQ_REQUIRE_DATA();
  const std::string config = scratch("fog.toml");
  const json c = calibrate(config);
  std::vector<double> scores;
  for (const auto& f : c["frames"]) scores.push_back(f["score"].get<double>());
  ASSERT_EQ(scores.size(), 21u);
  std::sort(scores.begin(), scores.end());
  const json& cal = c["calibration"];
  EXPECT_EQ(cal["frames"], 21);
  EXPECT_EQ(cal["model"], "hdl32");
  EXPECT_DOUBLE_EQ(cal["median"].get<double>(), scores[10]);
  ASSERT_EQ(cal["thresholds"].size(), 2u);
  // floor(0.05 * 21) = 1 frame below: midway between the 1st and 2nd smallest;
  // floor(0.1 * 21) = 2: between the 2nd and the 3rd.
  EXPECT_EQ(cal["thresholds"][0]["fpr"], 0.05);
  EXPECT_DOUBLE_EQ(cal["thresholds"][0]["threshold"].get<double>(), (scores[0] + scores[1]) / 2);
  EXPECT_DOUBLE_EQ(cal["thresholds"][1]["threshold"].get<double>(), (scores[1] + scores[2]) / 2);
  const double error_below = (scores[0] + scores[1]) / 2, warn_below = (scores[1] + scores[2]) / 2;

  // score --config: the same scores (calibrate's gamma-ref is in the file), judged.
  auto r = test::run_cli("score --backend cpu --config " + q(config) + " " + fog_frames());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto records = lines(r.out);
  ASSERT_EQ(records.size(), 21u);
  int levels[4] = {0, 0, 0, 0};
  for (const auto& rec : records) {
    const double s = rec["score"].get<double>();
    EXPECT_DOUBLE_EQ(rec["threshold"].get<double>(), error_below);
    EXPECT_DOUBLE_EQ(rec["warn_threshold"].get<double>(), warn_below);
    const int want = s < error_below ? 2 : s < warn_below ? 1 : 0;
    EXPECT_EQ(rec["level"], want) << rec["source"] << " score " << s;
    EXPECT_EQ(rec["anomalous"], s < error_below);
    const double p = rec["percentile"].get<double>();
    EXPECT_GE(p, 0.0);
    EXPECT_LE(p, 100.0);
    EXPECT_TRUE(rec.contains("z_score"));
    ++levels[want];
  }
  // With no ties, exactly floor(rate * n) frames of the calibration set fall below each
  // threshold (the cpu backend agrees with calibrate's reference to far below the gaps).
  EXPECT_EQ(levels[2], 1);
  EXPECT_EQ(levels[1], 1);
  EXPECT_EQ(levels[0], 19);

  // --threshold wins over the file: one threshold, ERROR below it, no WARN.
  auto t = test::run_cli("score --backend cpu --config " + q(config) + " --threshold 1 " +
                         q(test::data_path("radiate_fog_hdl32/velo_lidar/000018.csv")) + " " +
                         q(scratch("missing.csv")));
  EXPECT_EQ(t.exit_code, 1);
  const auto two = lines(t.out);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0]["threshold"], 1);
  EXPECT_FALSE(two[0].contains("warn_threshold"));
  EXPECT_EQ(two[0]["anomalous"], true);
  EXPECT_EQ(two[0]["level"], 2);
  EXPECT_EQ(two[1]["status"], "error");  // an unreadable frame: nothing judged, STALE
  EXPECT_TRUE(two[1]["anomalous"].is_null());
  EXPECT_EQ(two[1]["level"], 3);

  // No threshold known: no verdict fields.
  auto plain = test::run_cli(std::string("score --backend cpu") + kSetup +
                             q(test::data_path("radiate_fog_hdl32/velo_lidar/000018.csv")));
  ASSERT_EQ(plain.exit_code, 0);
  EXPECT_FALSE(json::parse(plain.out).contains("level"));
}

TEST(CliVerdicts, ScanSummaryCountsLevelsAndReplayPrintsThem) {
  LIDARQ_REQUIRE_DATA();
  const std::string config = scratch("fog_scan.toml");
  calibrate(config);
  const std::string out = scratch("fog.jsonl"), summary = scratch("fog_summary.json");
  auto r = test::run_cli("scan " + q(test::data_path("radiate_fog_hdl32/velo_lidar")) +
                         " --backend cpu --config " + q(config) + " --output " + q(out) +
                         " --summary " + q(summary));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(summary);
  const json s = json::parse(in);
  EXPECT_EQ(s["levels"]["OK"], 19);
  EXPECT_EQ(s["levels"]["WARN"], 1);
  EXPECT_EQ(s["levels"]["ERROR"], 1);
  EXPECT_EQ(s["levels"]["STALE"], 0);
  EXPECT_EQ(s["anomalous"], 1);
  ASSERT_EQ(s["below_threshold"].size(), 1u);  // below the ERROR threshold, the anomalous one
  EXPECT_NE(r.err.find("1 ERROR"), std::string::npos) << r.err;

  // The replay takes the same config: its debounce thresholds and the verdicts come from it.
  auto replay = test::run_tool(
      "lidarq-monitor-replay", q(test::data_path("radiate_fog_hdl32")) + " --config " + q(config) +
                                   " --backend cpu --as-fast-as-possible --verbose");
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  EXPECT_NE(replay.out.find("state unknown -> "), std::string::npos) << replay.out;
  EXPECT_NE(replay.out.find(" level="), std::string::npos) << replay.out;
  std::size_t frame_lines = 0, errors = 0;
  std::istringstream lines_in(replay.out);
  for (std::string line; std::getline(lines_in, line);) {
    if (line.rfind("frame ", 0) != 0) continue;
    ++frame_lines;
    EXPECT_NE(line.find(" threshold="), std::string::npos) << line;
    errors += line.find(" frame_level=2 ") != std::string::npos;
  }
  EXPECT_EQ(frame_lines, 21u);
  EXPECT_EQ(errors, 1u);
}

TEST(CliVerdicts, TooFewFramesForARateIsAnErrorAndWritesNothing) {
  LIDARQ_REQUIRE_DATA();
  const std::string config = scratch("too_few.toml");
  auto r = test::run_cli(std::string("calibrate") + kSetup + "--out " + q(config) + " " + fog_frames());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("21 nominal frames are too few"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("0.01 needs at least 100"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("0.05 needs"), std::string::npos) << r.err;  // 21 frames are enough
  EXPECT_FALSE(fs::exists(config));
  EXPECT_EQ(test::run_cli("calibrate --fpr 0,5 x.bin").exit_code, 2);
}

// `lidarq calibrate --fpr none ARGS --out CONFIG CAPTURE`, and the config it wrote ("" when the
// command failed, which the test is told of).
std::string calibrated_config(const std::string& args, const std::string& capture,
                              const std::string& config) {
  auto r = test::run_cli("calibrate --fpr none " + args + " --out " + q(config) + " " + q(capture));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(config);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(CliVerdicts, CalibrateOnACaptureWritesTheUnitsModelAndSerial) {
  LIDARQ_REQUIRE_DATA();
  // The OS-0-128's metadata says prod_line "OS-0-128", prod_sn "122150000150": the serial is a
  // name, so it is written quoted (as a number it would lose leading zeros of other units').
  const std::string capture = test::data_path("ouster_pcaps/OS-0-128-U1_v2.3.0_1024x10.pcap");
  const std::string config = scratch("ouster_unit.toml");
  const std::string text = calibrated_config("", capture, config);
  EXPECT_NE(text.find("calibration-model = \"OS-0-128\"\n"), std::string::npos) << text;
  EXPECT_NE(text.find("calibration-serial = \"122150000150\"\n"), std::string::npos) << text;
  auto scored = test::run_cli("score --config " + q(config) + " " + q(capture));
  EXPECT_EQ(scored.exit_code, 0) << scored.err;
}

// Frames of two units in one calibration (two Ouster captures, two serials) would give
// thresholds that fit neither (docs/EVALUATION.md section 8): an error naming both, no file.
TEST(CliVerdicts, CalibrateRefusesFramesOfSeveralUnits) {
  LIDARQ_REQUIRE_DATA();
  const std::string a = test::data_path("ouster_pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap");
  const std::string b = test::data_path("ouster_pcaps/OS-0-128-U1_v2.3.0_1024x10.pcap");
  const std::string config = scratch("two_units.toml");
  std::filesystem::remove(config);
  auto r = test::run_cli("calibrate --sensor os1-128 --fpr none --out " + q(config) + " " + q(a) +
                         " " + q(b));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("2 units (OS-1-128 (serial 122201000998), OS-0-128 (serial 122150000150))"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(config));
  // One unit's frames, from one capture, are fine.
  EXPECT_EQ(test::run_cli("calibrate --sensor os1-128 --fpr none --out " + q(config) + " " + q(a))
                .exit_code,
            0);
}

// Each Ouster intensity field has its own gamma-ref (signal runs to thousands, reflectivity
// 0-255): the config names the field its gamma-ref is a mean of, and scoring another field
// under it is refused instead of judging every frame by the wrong scale.
TEST(CliVerdicts, CalibrateOnACaptureNamesItsIntensityFieldAndAnotherFieldIsRefused) {
  LIDARQ_REQUIRE_DATA();
  const std::string rng19 = test::data_path("ouster_pcaps/OS-2-128-U1_v2.3.0_1024x10.pcap");
  const std::string rng15 = test::data_path("ouster_pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap");
  const std::string config = scratch("ouster_signal.toml");
  const std::string text = calibrated_config("--sensor os2-128", rng19, config);
  EXPECT_NE(text.find("intensity-field = \"signal\"\n"), std::string::npos) << text;

  auto scored = test::run_cli("score --backend cpu --config " + q(config) + " " + q(rng19));
  ASSERT_EQ(scored.exit_code, 0) << scored.err;
  const auto record = nlohmann::json::parse(scored.out.substr(0, scored.out.find('\n')));
  EXPECT_EQ(record["intensity_field"], "signal");

  auto other = test::run_cli("score --backend cpu --config " + q(config) +
                             " --intensity-field reflectivity " + q(rng19));
  EXPECT_NE(other.exit_code, 0);
  EXPECT_TRUE(other.out.empty()) << other.out;
  EXPECT_NE(other.err.find("is a mean of signal, and each field has its own"), std::string::npos)
      << other.err;
  EXPECT_EQ(std::count(other.err.begin(), other.err.end(), '\n'), 1) << other.err;
  // Its own gamma-ref given, the other field is scored.
  auto own = test::run_cli("score --backend cpu --config " + q(config) +
                           " --intensity-field reflectivity --gamma-ref 55 " + q(rng19));
  EXPECT_EQ(own.exit_code, 0) << own.err;

  // RNG15_RFL8_NIR8 has no signal: its frames are reflectivity, and one gamma-ref for both
  // captures would be neither's.
  auto mixed = test::run_cli("calibrate --fpr none --sensor os1-128 --out " +
                             q(scratch("mixed.toml")) + " " + q(rng19) + " " + q(rng15));
  EXPECT_NE(mixed.exit_code, 0);
  EXPECT_NE(mixed.err.find("intensity is of two fields (reflectivity in "), std::string::npos) << mixed.err;
  EXPECT_FALSE(std::filesystem::exists(scratch("mixed.toml")));
  // One field named for both, the fields agree; what is refused then is the two units.
  auto both = test::run_cli("calibrate --fpr none --sensor os1-128 --intensity-field reflectivity --out " +
                            q(scratch("both.toml")) + " " + q(rng19) + " " + q(rng15));
  EXPECT_EQ(both.exit_code, 1) << both.err;
  EXPECT_EQ(both.err.find("two fields"), std::string::npos) << both.err;
  EXPECT_NE(both.err.find("2 units"), std::string::npos) << both.err;
  auto one = test::run_cli("calibrate --fpr none --sensor os1-128 --intensity-field reflectivity --out " +
                           q(scratch("one.toml")) + " " + q(rng15));
  EXPECT_EQ(one.exit_code, 0) << one.err;
}

}  // namespace
}  // namespace lidarq
