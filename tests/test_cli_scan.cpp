// `lidarq scan` as a user runs it on the RADIATE fog sequence: one record per frame, the
// timeline, kills at random moments resumed with nothing lost or duplicated, SIGTERM, a bad
// file in the middle, input selection, reports, config precedence, sensor presets and the
// fallback from a missing device.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"
#include "support/text_files.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::run_cli;

constexpr int kFogFrames = 21;

std::string quoted(const std::string& s) { return "'" + s + "'"; }
// "000018.csv" for frame 18.
std::string fmt_frame(int n) {
  std::string digits = std::to_string(n);
  return std::string(6 - digits.size(), '0') + digits + ".csv";
}

// The record's "grid" of a frame projected with a sensor preset's geometry and default cell.
json preset_grid(const std::string& sensor, int cols = 0) {
  auto p = sensor_preset(sensor, cols);
  EXPECT_TRUE(p.ok());
  return json({{"rows", p->geometry.rows / p->cell_rows},
               {"cols", p->geometry.cols / p->cell_cols},
               {"cell_rows", p->cell_rows},
               {"cell_cols", p->cell_cols}});
}

std::string fog_dir() { return test::data_path("radiate_fog_hdl32/velo_lidar"); }

// A fresh scratch directory of this test's own.
fs::path scratch(const std::string& name) {
  fs::path p = fs::path(test::temp_dir()) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<json> parse_lines(const std::string& text) { return test::json_lines(text); }
std::vector<json> read_records(const fs::path& p) { return parse_lines(slurp(p)); }

// source -> score of the records, failing the test on a source seen twice.
std::map<std::string, double> scores_by_source(const std::vector<json>& records) {
  std::map<std::string, double> out;
  for (const auto& r : records) {
    const std::string src = r["source"];
    EXPECT_EQ(out.count(src), 0u) << "duplicate record for " << src;
    out[src] = r["score"].is_number() ? r["score"].get<double>() : -1.0;
  }
  return out;
}

// A shell command line with `lidarq` in front, outputs captured like run_cli's.
test::CommandResult run_shell(const std::string& before, const std::string& args) {
  static int counter = 0;
  const fs::path dir = test::temp_dir();
  const fs::path out = dir / ("sh" + std::to_string(counter) + ".out");
  const fs::path err = dir / ("sh" + std::to_string(counter++) + ".err");
  const std::string cmd = before + " '" + LIDARQ_CLI + "' " + args + " >'" + out.string() +
                          "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  test::CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

// `lidarq <args>` started in the background; stderr goes to `err`.
pid_t spawn(const std::string& args, const fs::path& err) {
  const std::string cmd = std::string("exec '") + LIDARQ_CLI + "' " + args + " </dev/null >/dev/null 2>'" +
                          err.string() + "'";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// The exit code (or 128 + signal) of a spawned process.
int wait_for(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// A directory of `copies` x 21 fog frames (symbolic links with distinct names): a sequence
// long enough to be interrupted while it runs.
fs::path long_sequence(const std::string& name, int copies) {
  const fs::path dir = scratch(name);
  for (int c = 0; c < copies; ++c)
    for (const auto& e : fs::directory_iterator(fog_dir()))
      fs::create_symlink(fs::absolute(e.path()),
                         dir / ("c" + std::to_string(c) + "_" + e.path().filename().string()));
  return dir;
}

TEST(CliScan, FogSequenceRecordsAndTimeline) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = scratch("fog");
  const fs::path out = dir / "out.jsonl", png = dir / "t.png";
  auto r = run_cli("scan " + quoted(fog_dir()) + " --sensor hdl32 --backend cpu --output " +
                   quoted(out.string()) + " --timeline " + quoted(png.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << "records go to --output, not stdout";
  const auto records = read_records(out);
  ASSERT_EQ(records.size(), static_cast<std::size_t>(kFogFrames));
  const auto scores = scores_by_source(records);
  EXPECT_EQ(scores.size(), static_cast<std::size_t>(kFogFrames));
  for (int i = 0; i < kFogFrames; ++i) {
    const json& rec = records[i];
    EXPECT_EQ(rec["index"], i);
    EXPECT_EQ(rec["status"], "ok") << rec.dump();
    EXPECT_EQ(fs::path(rec["source"].get<std::string>()).filename().string(),
              fmt_frame(18 + i));
    // --sensor hdl32: 32 x 1024 pixels in the preset's default cells.
    EXPECT_EQ(rec["grid"], preset_grid("hdl32"));
    EXPECT_EQ(rec["backend"], "cpu");
    EXPECT_GT(rec["score"].get<double>(), 0.0);
  }
  const std::string image = slurp(png);
  ASSERT_GT(image.size(), 2000u);
  EXPECT_EQ(image.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_FALSE(fs::exists(png.string() + ".tmp"));
}

TEST(CliScan, KilledAtRandomMomentsAndResumedLosesNothing) {
  LIDARQ_REQUIRE_DATA();
  // 252 frames: long enough on an idle machine that short kills land while it runs.
  const fs::path seq = long_sequence("kill_seq", 12);
  const std::string common = quoted(seq.string()) + " --sensor hdl32 --backend cpu --queue 2";
  const fs::path dir = scratch("kill");
  const fs::path whole = dir / "whole.jsonl", out = dir / "out.jsonl";
  auto r = run_cli("scan " + common + " --output " + quoted(whole.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto expected = scores_by_source(read_records(whole));
  ASSERT_EQ(expected.size(), 252u);

  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> delay_ms(5, 150);
  int killed_mid_run = 0;
  for (int i = 0; i < 5; ++i) {
    const pid_t pid = spawn("scan " + common + " --resume --output " + quoted(out.string()),
                            dir / "kill.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    kill(pid, SIGKILL);
    if (wait_for(pid) == 128 + SIGKILL) ++killed_mid_run;
  }
  // With delays this short at least one kill lands while frames are still being scored.
  EXPECT_GT(killed_mid_run, 0);
  for (int attempt = 0; attempt < 3; ++attempt) {
    r = run_cli("scan " + common + " --resume --output " + quoted(out.string()));
    if (r.exit_code == 0) break;
  }
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto records = read_records(out);
  EXPECT_EQ(records.size(), 252u) << "one record per frame, none lost and none twice";
  const auto got = scores_by_source(records);
  ASSERT_EQ(got.size(), expected.size());
  for (const auto& [src, score] : expected) {
    ASSERT_EQ(got.count(src), 1u) << src;
    EXPECT_NEAR(got.at(src), score, 1e-12) << src;
  }
}

TEST(CliScan, PartialLastLineIsCutOffOnResume) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = scratch("partial");
  const fs::path out = dir / "out.jsonl";
  const std::string common = quoted(fog_dir()) + " --sensor hdl32 --backend cpu";
  auto r = run_cli("scan " + common + " --output " + quoted(out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string whole = slurp(out);
  // What a kill in the middle of the 6th write leaves: 5 records and half of the next.
  std::size_t cut = 0;
  for (int i = 0; i < 5; ++i) cut = whole.find('\n', cut) + 1;
  const std::size_t half = cut + (whole.find('\n', cut) - cut) / 2;
  std::ofstream(out, std::ios::binary | std::ios::trunc) << whole.substr(0, half);

  r = run_cli("scan " + common + " --resume --output " + quoted(out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("5 frames done, 16 to go"), std::string::npos) << r.err;
  const auto records = read_records(out);
  ASSERT_EQ(records.size(), static_cast<std::size_t>(kFogFrames));
  EXPECT_EQ(scores_by_source(records), scores_by_source(parse_lines(whole)));

  // Without --resume an output with records is refused, not overwritten.
  r = run_cli("scan " + common + " --output " + quoted(out.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  EXPECT_EQ(read_records(out).size(), static_cast<std::size_t>(kFogFrames));
}

TEST(CliScan, ResumeWithOtherSettingsIsRefusedAndTheFileUntouched) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = scratch("resume_setup");
  const fs::path out = dir / "out.jsonl";
  const std::string common = quoted(fog_dir()) + " --sensor hdl32 --backend cpu --every 7";
  auto r = run_cli("scan " + common + " --output " + quoted(out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto written = read_records(out);
  ASSERT_EQ(written.size(), 3u);
  for (const auto& rec : written) {
    EXPECT_EQ(rec["setup"]["sensor"], "hdl32");
    EXPECT_TRUE(rec["lidarq_version"].is_string());
  }
  // Two records and half of the third: even the partial line must stay as it is.
  const std::string whole = slurp(out);
  const std::size_t two = whole.find('\n', whole.find('\n') + 1) + 1;
  const std::string before = whole.substr(0, two + 20);
  std::ofstream(out, std::ios::binary | std::ios::trunc) << before;

  r = run_cli("scan " + common + " --gamma-ref 10 --cell 2x64 --resume --output " +
              quoted(out.string()));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(slurp(out), before);
  EXPECT_NE(r.err.find("other settings"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("gamma_ref null there, 10.0 here"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cell \"4x128\" there, \"2x64\" here"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("sensor"), std::string::npos) << r.err;  // only what differs
  EXPECT_TRUE(r.out.empty());
  // The sensor's default (hdl64) is another setting too.
  r = run_cli("scan " + quoted(fog_dir()) + " --backend cpu --every 7 --resume --output " +
              quoted(out.string()));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("sensor \"hdl32\" there, \"hdl64\" here"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(out), before);

  // A record without "setup" (an older lidarq) cannot be checked: refused the same way.
  json old = written[0];
  old.erase("setup");
  old.erase("lidarq_version");
  std::ofstream(out, std::ios::binary | std::ios::trunc) << old.dump() << "\n";
  const std::string legacy = slurp(out);
  r = run_cli("scan " + common + " --resume --output " + quoted(out.string()));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("no \"setup\""), std::string::npos) << r.err;
  EXPECT_EQ(slurp(out), legacy);

  // The same settings resume.
  std::ofstream(out, std::ios::binary | std::ios::trunc) << before;
  r = run_cli("scan " + common + " --resume --output " + quoted(out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(scores_by_source(read_records(out)), scores_by_source(written));
}

TEST(CliScan, SigtermStopsCleanlyAndResumes) {
  LIDARQ_REQUIRE_DATA();
  const fs::path seq = long_sequence("term_seq", 5);  // 105 frames
  const fs::path dir = scratch("term");
  const fs::path out = dir / "out.jsonl", err = dir / "term.err";
  const std::string common = quoted(seq.string()) + " --sensor hdl32 --backend cpu";
  const pid_t pid = spawn("scan " + common + " --output " + quoted(out.string()), err);
  // Wait for the first record, so the signal arrives mid-sequence.
  for (int i = 0; i < 3000 && slurp(out).find('\n') == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_for(pid), 143) << slurp(err);
  const std::string message = slurp(err);
  EXPECT_NE(message.find("SIGTERM"), std::string::npos) << message;
  EXPECT_NE(message.find("--resume"), std::string::npos) << message;
  EXPECT_NE(message.find(" of 105 frames;"), std::string::npos) << message;  // files: a known count
  const std::string text = slurp(out);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n') << "a clean stop leaves no partial record";
  const std::size_t before = read_records(out).size();
  EXPECT_LT(before, 105u);

  auto r = run_cli("scan " + common + " --resume --output " + quoted(out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto records = read_records(out);
  EXPECT_EQ(records.size(), 105u);
  EXPECT_EQ(scores_by_source(records).size(), 105u);
}

TEST(CliScan, BadFileInTheMiddleGivesAnErrorRecordAndExit1) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = scratch("bad");
  const fs::path frames = dir / "frames";
  fs::create_directories(frames);
  for (const auto& e : fs::directory_iterator(fog_dir())) fs::copy_file(e.path(), frames / e.path().filename());
  std::ofstream(frames / "000028b.csv") << "1.0,2.0,oops\n3,4\n";  // sorts between 28 and 29
  const fs::path out = dir / "out.jsonl";
  auto r = run_cli("scan " + quoted(frames.string()) + " --sensor hdl32 --backend cpu --output " +
                   quoted(out.string()));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("000028b.csv"), std::string::npos) << r.err;
  const auto records = read_records(out);
  ASSERT_EQ(records.size(), static_cast<std::size_t>(kFogFrames + 1));
  int errors = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const bool bad = records[i]["source"].get<std::string>().ends_with("000028b.csv");
    EXPECT_EQ(records[i]["status"], bad ? "error" : "ok") << records[i].dump();
    if (bad) {
      ++errors;
      EXPECT_EQ(i, 11u);
      EXPECT_EQ(records[i]["index"], 11);
      EXPECT_EQ(records[i]["error_code"], "parse");
    }
  }
  EXPECT_EQ(errors, 1);
}

TEST(CliScan, EveryFilesFromAndTimestamps) {
  LIDARQ_REQUIRE_DATA();
  auto r = run_cli("scan " + quoted(fog_dir()) + " --sensor hdl32 --backend cpu --every 5 " +
                   "--timestamps " + quoted(test::data_path("radiate_fog_hdl32/velo_lidar.txt")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto records = parse_lines(r.out);
  ASSERT_EQ(records.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(records[i]["index"], 5 * i);
    EXPECT_EQ(fs::path(records[i]["source"].get<std::string>()).filename().string(), fmt_frame(18 + 5 * i));
  }
  // velo_lidar.txt: "Frame: 000018 Time: 1574859771.700975000", frames 0.1 s apart.
  EXPECT_NEAR(records[0]["timestamp"].get<double>(), 1574859771.700975, 1e-6);
  EXPECT_NEAR(records[1]["timestamp"].get<double>() - records[0]["timestamp"].get<double>(), 0.5, 0.01);

  // The same three frames named on stdin, in the order given.
  const fs::path list = scratch("list") / "list.txt";
  std::ofstream(list) << fog_dir() + "/000030.csv\n" << fog_dir() + "/000019.csv\n\n"
                      << fog_dir() + "/000025.csv\n";
  r = run_shell("cat " + quoted(list.string()) + " |", "scan --files-from - --sensor hdl32 --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  records = parse_lines(r.out);
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[0]["source"], fog_dir() + "/000030.csv");
  EXPECT_EQ(records[1]["source"], fog_dir() + "/000019.csv");
  EXPECT_EQ(records[2]["source"], fog_dir() + "/000025.csv");
  EXPECT_EQ(records[2]["index"], 2);

  r = run_cli("scan " + quoted(fog_dir()) + " --backend cpu --timestamps " + quoted(list.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a timestamp"), std::string::npos) << r.err;
}

TEST(CliScan, ThresholdSummaryAndCsv) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = scratch("reports");
  const fs::path out = dir / "out.jsonl", csv = dir / "out.csv", summary = dir / "summary.json";
  // The median score of the sequence, so that about half the frames fall below it.
  auto r = run_cli("scan " + quoted(fog_dir()) + " --sensor hdl32 --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<double> scores;
  for (const auto& rec : parse_lines(r.out)) scores.push_back(rec["score"]);
  ASSERT_EQ(scores.size(), static_cast<std::size_t>(kFogFrames));
  std::vector<double> sorted = scores;
  std::sort(sorted.begin(), sorted.end());
  const double threshold = sorted[kFogFrames / 2];

  r = run_cli("scan " + quoted(fog_dir()) + " --sensor hdl32 --backend cpu --output " +
              quoted(out.string()) + " --csv " + quoted(csv.string()) + " --summary " +
              quoted(summary.string()) + " --threshold " + std::to_string(threshold));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json s = json::parse(slurp(summary));
  EXPECT_EQ(s["frames"], kFogFrames);
  EXPECT_EQ(s["status"], json({{"ok", kFogFrames}}));
  EXPECT_EQ(s["backends"], json({{"cpu", kFogFrames}}));
  std::set<int> below;
  for (int i = 0; i < kFogFrames; ++i)
    if (scores[i] < std::stod(std::to_string(threshold))) below.insert(i);
  ASSERT_EQ(s["below_threshold"].size(), below.size());
  EXPECT_GE(below.size(), 8u);
  for (const auto& b : s["below_threshold"]) {
    EXPECT_EQ(below.count(b["index"].get<int>()), 1u) << b.dump();
    EXPECT_NE(r.err.find(b["source"].get<std::string>()), std::string::npos) << "listed on stderr";
  }
  EXPECT_NE(r.err.find(std::to_string(below.size()) + " frames score below"), std::string::npos) << r.err;

  std::istringstream table(slurp(csv));
  std::string line;
  std::getline(table, line);
  EXPECT_EQ(line, "index,timestamp,source,status,score,cells_occupied,points_in,points_used,"
                  "backend,device,error");
  const auto records = read_records(out);
  for (int i = 0; i < kFogFrames; ++i) {
    ASSERT_TRUE(std::getline(table, line));
    std::vector<std::string> f;
    std::stringstream fields(line);
    for (std::string x; std::getline(fields, x, ',');) f.push_back(x);
    ASSERT_GE(f.size(), 10u) << line;
    EXPECT_EQ(f[0], std::to_string(i));
    EXPECT_EQ(f[1], "");
    EXPECT_EQ(f[2], records[i]["source"]);
    EXPECT_EQ(f[3], "ok");
    EXPECT_EQ(std::stod(f[4]), records[i]["score"].get<double>());
    EXPECT_EQ(f[6], std::to_string(records[i]["points_in"].get<uint64_t>()));
    EXPECT_EQ(f[8], "cpu");
  }
  EXPECT_FALSE(std::getline(table, line)) << "one row per frame";
}

TEST(CliScan, ConfigFilePrecedence) {
  LIDARQ_REQUIRE_DATA();
  const fs::path dir = scratch("config");
  const std::string frame = quoted(fog_dir() + "/000018.csv");
  const fs::path toml = dir / "scan.toml";
  // The file overrides the sensor preset's cell and columns (1024).
  std::ofstream(toml) << "sensor = \"hdl32\"\ncell = \"8x64\"\ncols = 2048\nbackend = \"cpu\"\n"
                         "gamma-ref = 10\n";
  auto r = run_cli("scan " + frame + " --config " + quoted(toml.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto rec = parse_lines(r.out).at(0);
  EXPECT_EQ(rec["grid"], json({{"rows", 4}, {"cols", 32}, {"cell_rows", 8}, {"cell_cols", 64}}));
  EXPECT_EQ(rec["intensity_multiplier"]["gamma_ref"], 10.0);
  EXPECT_EQ(rec["backend"], "cpu");
  // The command line overrides the file.
  r = run_cli("scan " + frame + " --config " + quoted(toml.string()) + " --cell 4x128 --gamma-ref 20");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rec = parse_lines(r.out).at(0);
  EXPECT_EQ(rec["grid"], json({{"rows", 8}, {"cols", 16}, {"cell_rows", 4}, {"cell_cols", 128}}));
  EXPECT_EQ(rec["intensity_multiplier"]["gamma_ref"], 20.0);
  // JSON works the same; `lidarq score` takes the same file.
  const fs::path js = dir / "score.json";
  std::ofstream(js) << R"({"sensor": "hdl32", "cell": "2x64", "backend": "cpu"})";
  r = run_cli("score " + frame + " --config " + quoted(js.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(parse_lines(r.out).at(0)["grid"],
            json({{"rows", 16}, {"cols", 16}, {"cell_rows", 2}, {"cell_cols", 64}}));
  // Sequence options come from the file too.
  const fs::path seq = dir / "seq.toml";
  std::ofstream(seq) << "sensor = \"hdl32\"\nbackend = \"cpu\"\nevery = 10\n";
  r = run_cli("scan " + quoted(fog_dir()) + " --config " + quoted(seq.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto every = parse_lines(r.out);
  ASSERT_EQ(every.size(), 3u);
  EXPECT_EQ(every[2]["index"], 20);
  // An unknown key names the file and the key.
  std::ofstream(toml) << "sensor = \"hdl32\"\ncel = \"8x64\"\n";
  r = run_cli("scan " + frame + " --config " + quoted(toml.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(toml.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'cel'"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(CliScan, SensorPresetAndRowsFromRing) {
  LIDARQ_REQUIRE_DATA();
  const std::string frame = quoted(fog_dir() + "/000020.csv");
  // Without --sensor: the built-in default, the hdl64 preset (64 x 2048 in cells of 4 x 64).
  auto r = run_cli("scan " + frame + " --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto plain = parse_lines(r.out).at(0);
  EXPECT_EQ(plain["grid"], preset_grid("hdl64"));
  EXPECT_EQ(plain["grid"], json({{"rows", 16}, {"cols", 32}, {"cell_rows", 4}, {"cell_cols", 64}}));
  // The HDL-32E's field of view (-30.67..+10.67) keeps the points KITTI's -25..+3 drops.
  r = run_cli("scan " + frame + " --backend cpu --sensor hdl32 --rows-from ring");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto ring = parse_lines(r.out).at(0);
  EXPECT_EQ(ring["grid"], preset_grid("hdl32"));
  EXPECT_EQ(ring["points_dropped"]["out_of_fov"], 0);
  EXPECT_GT(plain["points_dropped"]["out_of_fov"].get<int>(), 0);
  // An explicit --cols overrides the preset.
  r = run_cli("scan " + frame + " --backend cpu --sensor hdl32 --cols 512");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(parse_lines(r.out).at(0)["grid"], preset_grid("hdl32", 512));
  EXPECT_EQ(preset_grid("hdl32", 512)["cols"].get<int>() * 2, preset_grid("hdl32")["cols"].get<int>());
  r = run_cli("scan " + frame + " --backend cpu --sensor hdl99");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown sensor 'hdl99'"), std::string::npos) << r.err;
}

TEST(CliScan, VulkanAgreesWithCpuAndMissingDeviceFallsBack) {
  LIDARQ_REQUIRE_DATA();
  const std::string args = "scan " + quoted(fog_dir()) + " --sensor hdl32 --every 4 --backend ";
  auto cpu = run_cli(args + "cpu");
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  auto vk = run_cli(args + "vulkan");
  ASSERT_EQ(vk.exit_code, 0) << vk.err;
  const auto c = parse_lines(cpu.out), v = parse_lines(vk.out);
  ASSERT_EQ(c.size(), 6u);
  ASSERT_EQ(v.size(), 6u);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(v[i]["backend"], "vulkan");
    EXPECT_EQ(v[i]["source"], c[i]["source"]);
    EXPECT_NEAR(v[i]["score"].get<double>(), c[i]["score"].get<double>(), 1e-4);
  }
  // No device 99: one warning, and the cpu backend scores every frame.
  auto fb = run_cli(args + "vulkan --device 99");
  ASSERT_EQ(fb.exit_code, 0) << fb.err;
  EXPECT_NE(fb.err.find("warning"), std::string::npos) << fb.err;
  EXPECT_NE(fb.err.find("no_device"), std::string::npos) << fb.err;
  EXPECT_NE(fb.err.find("cpu backend"), std::string::npos) << fb.err;
  const auto f = parse_lines(fb.out);
  ASSERT_EQ(f.size(), 6u);
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_EQ(f[i]["backend"], "cpu");
    EXPECT_EQ(f[i]["score"], c[i]["score"]);
  }
}

}  // namespace
}  // namespace lidarq
