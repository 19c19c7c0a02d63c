// ROS recordings through the real commands: `lidarq score`, `scan` and its --resume, `render
// --frame`, `calibrate`, `info`, --topic, --intensity-field, and `lidarq-monitor-replay`, on bags written from
// the real frames of ../shared/data (support/bag_fixtures): ROS 1 by python3-rosbag, MCAP and
// rosbag2 SQLite by the spec-following writers. Each frame of a bag gives what its own file
// gives.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/bag_fixtures.hpp"
#include "support/test_env.hpp"
#include "support/text_files.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ros::MessageEncoding;
using test::run_cli;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::string slurp(const std::string& path) { return test::read_text(path); }
std::vector<json> parse_lines(const std::string& text) { return test::json_lines(text); }

/// The three bags of the test frames, one per container: kind -> path.
const std::map<std::string, std::string>& bags() {
  static const std::map<std::string, std::string> made = [] {
    std::map<std::string, std::string> m;
    const auto cdr = test::records_of(test::test_frames(), MessageEncoding::cdr);
    m["mcap"] = test::write_mcap("cli.mcap", cdr, {});
    const fs::path dir = fs::path(test::temp_dir()) / "cli_rosbag2";
    fs::create_directories(dir);
    if (test::write_rosbag2_sqlite((dir / "cli_0.db3").string(), cdr)) m["rosbag2-sqlite"] = dir.string();
    m["ros1-bag"] = test::ros1_fixture("lz4");
    return m;
  }();
  return made;
}

/// The frames' own files, scored by `lidarq score`: score per frame, in order.
const std::vector<double>& bin_scores() {
  static const std::vector<double> scores = [] {
    std::string files;
    for (const auto& b : test::test_frames().bins) files += " " + quoted(b);
    auto r = run_cli("score --backend cpu" + files);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::vector<double> out;
    for (const auto& rec : parse_lines(r.out)) out.push_back(rec.value("score", -1.0));
    return out;
  }();
  return scores;
}

TEST(CliBags, ScoreGivesEachFrameItsRecordAndTheScoreOfItsFileAndInfoItsTopics) {
  LIDARQ_REQUIRE_DATA();
  ASSERT_EQ(bin_scores().size(), 3u);
  for (const auto& [kind, path] : bags()) {
    SCOPED_TRACE(kind);
    ASSERT_FALSE(path.empty());
    auto r = run_cli("score --backend cpu " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto records = parse_lines(r.out);
    ASSERT_EQ(records.size(), 3u) << r.out;
    for (int i = 0; i < 3; ++i) {
      const json& rec = records[i];
      EXPECT_EQ(rec["source"], path);
      EXPECT_EQ(rec["topic"], "/points");
      EXPECT_EQ(rec["frame_index"], i);
      EXPECT_EQ(rec["frame_id"], "velodyne");
      EXPECT_EQ(rec["stamp_ns"], test::stamp_of(i)) << "the header stamp, to the nanosecond";
      EXPECT_NEAR(rec["timestamp"].get<double>(), test::stamp_of(i) * 1e-9, 1e-6);
      EXPECT_EQ(rec["score"].get<double>(), bin_scores()[i]) << rec.dump();
    }
  }
  // info: every container's topics, counts and first stamp.
  for (const auto& [kind, path] : bags()) {
    SCOPED_TRACE(kind);
    auto r = run_cli("info --json " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = json::parse(r.out, nullptr, false);
    ASSERT_TRUE(j.is_object()) << r.out;
    EXPECT_EQ(j["kind"], kind);
    EXPECT_EQ(j["messages"], 6);
    EXPECT_EQ(j["start_ns"], test::stamp_of(0));
    ASSERT_EQ(j["topics"].size(), 2u);
    EXPECT_EQ(j["topics"][1]["topic"], "/points");
    EXPECT_EQ(j["topics"][1]["messages"], 3);
  }
}

TEST(CliBags, ScanResumesACutOutputWithoutDuplicates) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = fs::path(test::temp_dir()) / "cli_scan";
  fs::create_directories(dir);
  for (const auto& [kind, path] : bags()) {
    SCOPED_TRACE(kind);
    const std::string whole = (dir / (kind + "_whole.jsonl")).string();
    const std::string out = (dir / (kind + ".jsonl")).string();
    const std::string common = quoted(path) + " --backend cpu --output ";
    auto r = run_cli("scan " + common + quoted(whole));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string text = slurp(whole);
    const auto all = parse_lines(text);
    ASSERT_EQ(all.size(), 3u) << text;
    // A run killed in the middle of the third record: two records and half a line.
    std::size_t cut = text.find('\n', text.find('\n') + 1) + 1;
    cut += (text.find('\n', cut) - cut) / 2;
    std::ofstream(out, std::ios::binary | std::ios::trunc) << text.substr(0, cut);
    r = run_cli("scan " + common + quoted(out) + " --resume");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto resumed = parse_lines(slurp(out));
    ASSERT_EQ(resumed.size(), 3u) << slurp(out);
    std::set<std::tuple<std::string, std::string, int64_t>> keys;
    for (std::size_t i = 0; i < resumed.size(); ++i) {
      keys.emplace(resumed[i]["source"], resumed[i]["topic"], resumed[i]["frame_index"]);
      EXPECT_EQ(resumed[i]["frame_index"], all[i]["frame_index"]);
      EXPECT_EQ(resumed[i]["score"], all[i]["score"]);
    }
    EXPECT_EQ(keys.size(), 3u) << "one record per frame, none twice";
    // Resumed again, with everything done: nothing is added.
    r = run_cli("scan " + common + quoted(out) + " --resume");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(parse_lines(slurp(out)).size(), 3u);
  }
}

TEST(CliBags, ScanResumeKeysFramesByTopic) {
  LIDARQ_REQUIRE_DATA();
  // Frames of /points done; the same file resumed with --topic /points_front is other frames
  // (frame 0 of it is not frame 0 of /points).
  const std::string path = test::two_cloud_topics_mcap("cli_two_scan.mcap");
  const std::string out = (fs::path(test::temp_dir()) / "two_topics.jsonl").string();
  auto r = run_cli("scan " + quoted(path) + " --topic /points --backend cpu --output " + quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("scan " + quoted(path) + " --topic /points_front --backend cpu --resume --output " +
              quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto records = parse_lines(slurp(out));
  ASSERT_EQ(records.size(), 3u) << slurp(out);
  EXPECT_EQ(records[2]["topic"], "/points_front");
  EXPECT_EQ(records[2]["frame_index"], 0);
}

/// The lines of a config that `lidarq calibrate` learnt (gamma-ref and calibration-*).
std::string learnt(const std::string& config) {
  std::istringstream in(slurp(config));
  std::string out;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("gamma-ref", 0) == 0 || line.rfind("calibration-", 0) == 0) out += line + "\n";
  return out;
}

TEST(CliBags, RenderFrameKAndCalibrateGiveWhatTheFramesFilesGive) {
  LIDARQ_REQUIRE_DATA();
  // "wrote PNG (WxH): score S, N of M occupied cells ...": all but the name is the frame's.
  auto drawn = [](const std::string& out) { return out.substr(std::min(out.find(" ("), out.size())); };
  auto r = run_cli("render --backend cpu --out " + quoted(test::fixture("render_file.png")) + " " +
                   quoted(test::test_frames().bins[1]));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string want = drawn(r.out);
  ASSERT_NE(want.find("occupied cells"), std::string::npos) << r.out;
  for (const auto& [kind, path] : bags()) {
    SCOPED_TRACE(kind);
    const std::string png = test::fixture("render_" + kind + ".png");
    r = run_cli("render --backend cpu --frame 1 --out " + quoted(png) + " " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(drawn(r.out), want) << "frame 1 of the bag is the second frame's file";
    EXPECT_EQ(slurp(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  }
  r = run_cli("render --backend cpu --frame 3 --out " + quoted(test::fixture("past.png")) + " " +
              quoted(bags().at("mcap")));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("frame 3 is past the end (the source has 3 frames)"), std::string::npos) << r.err;
  // calibrate learns from a bag what it learns from the frames' files.
  std::string files;
  for (const auto& b : test::test_frames().bins) files += " " + quoted(b);
  const std::string want_config = test::fixture("calibrated_files.toml");
  r = run_cli("calibrate --fpr none --out " + quoted(want_config) + files);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string learnt_from_files = learnt(want_config);
  ASSERT_NE(learnt_from_files.find("gamma-ref"), std::string::npos) << slurp(want_config);
  for (const auto& [kind, path] : bags()) {
    SCOPED_TRACE(kind);
    const std::string config = test::fixture("calibrated_" + kind + ".toml");
    r = run_cli("calibrate --fpr none --out " + quoted(config) + " " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(learnt(config), learnt_from_files);
  }
}

TEST(CliBags, SeveralCloudTopicsAreAnErrorListingThemAndTopicPicksOne) {
  LIDARQ_REQUIRE_DATA();
  const std::string path = test::two_cloud_topics_mcap("cli_two.mcap");
  auto r = run_cli("score --backend cpu " + quoted(path));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 PointCloud2 topics, pick one with --topic: /points "
                       "(sensor_msgs/msg/PointCloud2, 2 messages), /points_front "
                       "(sensor_msgs/msg/PointCloud2, 1 messages)"),
            std::string::npos)
      << r.err;
  r = run_cli("score --backend cpu --topic /points_front " + quoted(path));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto records = parse_lines(r.out);
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0]["topic"], "/points_front");
  EXPECT_EQ(records[0]["score"].get<double>(), bin_scores()[0]);
  r = run_cli("score --backend cpu --topic /nope " + quoted(path));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("no topic /nope (topics: "), std::string::npos) << r.err;
}

/// The test frames with their intensities in a `signal` field, `intensity` holding others
/// (records_with_field), one bag per container: kind -> path.
const std::map<std::string, std::string>& signal_bags() {
  static const std::map<std::string, std::string> made = [] {
    std::map<std::string, std::string> m;
    const auto cdr = test::records_with_field(test::test_frames(), MessageEncoding::cdr, "signal");
    m["mcap"] = test::write_mcap("cli_signal.mcap", cdr, {});
    const fs::path dir = fs::path(test::temp_dir()) / "cli_signal_rosbag2";
    fs::create_directories(dir);
    if (test::write_rosbag2_sqlite((dir / "cli_signal_0.db3").string(), cdr))
      m["rosbag2-sqlite"] = dir.string();
    m["ros1-bag"] = test::cached_ros1_bag(
        "cli_signal.bag",
        test::records_with_field(test::test_frames(), MessageEncoding::ros1, "signal"), "lz4");
    return m;
  }();
  return made;
}

TEST(CliBags, IntensityFieldPicksTheBagsFieldInScoreScanRenderCalibrateAndReplay) {
  LIDARQ_REQUIRE_DATA();
  // With the intensity multiplier on, a frame's score depends on its intensities: read from
  // `signal`, each frame of the bag scores as its own file.
  const std::string gamma = " --backend cpu --gamma-ref 9 ";
  std::string files;
  for (const auto& b : test::test_frames().bins) files += " " + quoted(b);
  auto r = run_cli("score" + gamma + files);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<double> want;
  for (const auto& rec : parse_lines(r.out)) want.push_back(rec.value("score", -1.0));
  ASSERT_EQ(want.size(), 3u);
  for (const auto& [kind, path] : signal_bags()) {
    SCOPED_TRACE(kind);
    ASSERT_FALSE(path.empty());
    r = run_cli("score" + gamma + "--intensity-field signal " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto records = parse_lines(r.out);
    ASSERT_EQ(records.size(), 3u) << r.out;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(records[i]["score"].get<double>(), want[i]) << records[i].dump();
      EXPECT_EQ(records[i]["intensity_field"], "signal") << "the record says which it read";
    }
    // Unnamed, `intensity` is read, as before: other scores, no intensity_field.
    r = run_cli("score" + gamma + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    records = parse_lines(r.out);
    ASSERT_EQ(records.size(), 3u) << r.out;
    EXPECT_FALSE(records[0].contains("intensity_field"));
    EXPECT_NE(records[0]["score"].get<double>(), want[0]);
    // scan reads it too.
    const std::string out = test::fixture("signal_" + kind + ".jsonl");
    r = run_cli("scan" + gamma + "--intensity-field signal --output " + quoted(out) +
                " " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    records = parse_lines(slurp(out));
    ASSERT_EQ(records.size(), 3u) << slurp(out);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(records[i]["score"].get<double>(), want[i]);
  }
  // A field the messages lack: every frame an error naming the file, the topic, the message,
  // the field and the fields they have.
  const std::string mcap = signal_bags().at("mcap");
  r = run_cli("score --backend cpu --intensity-field nope " + quoted(mcap));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(mcap + ": topic /points: message 0: no field 'nope' (--intensity-field); "
                              "the fields are x, y, z, intensity, signal"),
            std::string::npos)
      << r.err;
  const auto errors = parse_lines(r.out);
  ASSERT_EQ(errors.size(), 3u) << r.out;
  EXPECT_EQ(errors[2]["status"], "error");

  // render --frame K draws the frame its file draws.
  auto drawn = [](const std::string& text) { return text.substr(std::min(text.find(" ("), text.size())); };
  r = run_cli("render" + gamma + "--out " + quoted(test::fixture("signal_file.png")) + " " +
              quoted(test::test_frames().bins[1]));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string want_drawn = drawn(r.out);
  r = run_cli("render" + gamma + "--intensity-field signal --frame 1 --out " +
              quoted(test::fixture("signal_bag.png")) + " " + quoted(mcap));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(drawn(r.out), want_drawn);

  // calibrate learns from the named field what it learns from the files, and its config names
  // the field, so that scoring with the config alone reads it.
  const std::string from_files = test::fixture("signal_files.toml");
  r = run_cli("calibrate --fpr none --out " + quoted(from_files) + files);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string config = test::fixture("signal_bag.toml");
  r = run_cli("calibrate --fpr none --intensity-field signal --out " + quoted(config) + " " +
              quoted(mcap));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(learnt(config), learnt(from_files));
  EXPECT_NE(slurp(config).find("intensity-field = \"signal\""), std::string::npos) << slurp(config);
  r = run_cli("score --backend cpu --config " + quoted(config) + " " + quoted(mcap));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto configured = parse_lines(r.out);
  ASSERT_EQ(configured.size(), 3u) << r.out;
  EXPECT_EQ(configured[0]["intensity_field"], "signal");

  // lidarq-monitor-replay: the named field is read, a missing one makes every frame unreadable.
  r = test::run_tool("lidarq-monitor-replay",
                     quoted(mcap) + " --backend cpu --as-fast-as-possible --intensity-field signal");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("frames: 3 submitted, 3 scored, 0 dropped, 0 failed, 0 unreadable"),
            std::string::npos) << r.out;
  r = test::run_tool("lidarq-monitor-replay",
                     quoted(mcap) + " --backend cpu --as-fast-as-possible --intensity-field nope");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("frames: 0 submitted, 0 scored, 0 dropped, 0 failed, 3 unreadable"),
            std::string::npos) << r.out;
  EXPECT_NE(r.err.find("lidarq-monitor-replay: " + mcap + ": topic /points: message 2: no field "
                       "'nope' (--intensity-field)"),
            std::string::npos)
      << r.err;
}

TEST(CliBags, MonitorReplaysABagAtItsRecordedRate) {
  LIDARQ_REQUIRE_DATA();
  for (const auto& [kind, path] : bags()) {
    SCOPED_TRACE(kind);
    // As fast as possible: every frame scored, at its header stamp.
    auto r = test::run_tool("lidarq-monitor-replay",
                            quoted(path) + " --backend cpu --as-fast-as-possible --verbose");
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("frames: 3 submitted, 3 scored, 0 dropped, 0 failed, 0 unreadable"),
              std::string::npos) << r.out;
    EXPECT_NE(r.out.find(" t=1317000000.323 "), std::string::npos) << r.out;
  }
  // Paced: each frame due at its stamp's offset from the first, over --speed (the frames are
  // 0.1 s apart; --speed 0.25 replays them 0.4 s apart, slow enough that none is dropped). The schedule is checked, not the clock.
  const std::string mcap = bags().at("mcap");
  auto r = test::run_tool("lidarq-monitor-replay", quoted(mcap) + " --backend cpu --speed 0.25 --verbose");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("t=1317000000.123 due_s=0.000 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("t=1317000000.223 due_s=0.400 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("t=1317000000.323 due_s=0.800 "), std::string::npos) << r.out;
  // --topic picks one of several PointCloud2 topics; without it the error lists them.
  const std::string two = test::two_cloud_topics_mcap("replay_two.mcap");
  r = test::run_tool("lidarq-monitor-replay", quoted(two) + " --backend cpu --as-fast-as-possible");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("2 PointCloud2 topics, pick one with --topic"), std::string::npos) << r.err;
  r = test::run_tool("lidarq-monitor-replay",
                     quoted(two) + " --topic /points_front --backend cpu --as-fast-as-possible");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("frames: 1 submitted, 1 scored"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace lidarq
