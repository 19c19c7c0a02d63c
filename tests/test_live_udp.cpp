// The live path end to end on loopback: `lidarq replay-udp` sends a real capture's packets at
// the recorded rate to `lidarq monitor --udp`, whose records must equal the offline read of
// the same capture; with packets dropped, reordered and replaced by junk the monitor keeps
// going and marks the frames; when the sender stops, the state goes stale. Every wait here is
// bounded, and only the monitor process this test starts is ever stopped.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/test_env.hpp"

extern char** environ;

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

const std::string kCapture = "ouster_pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
const std::string kMeta = "ouster_pcaps/OS-1-128_v2.3.0_1024x10.json";

// A loopback UDP port nobody is using now.
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  ::close(fd);
  return ntohs(a.sin_port);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<Json> json_lines(const std::string& text) {
  std::vector<Json> out;
  std::size_t a = 0;
  while (a < text.size()) {
    std::size_t b = text.find('\n', a);
    if (b == std::string::npos) b = text.size();
    if (b > a) out.push_back(Json::parse(text.substr(a, b - a)));
    a = b + 1;
  }
  return out;
}

// The monitor, started with `args`, its stdout and stderr in files.
struct MonitorRun {
  std::vector<Json> lines;
  std::string err;
  int exit_code = -1;
};

MonitorRun run_live(const std::string& name, const std::string& replay_args,
                    const std::vector<std::string>& monitor_args = {}) {
  MonitorRun run;
  const fs::path dir = fs::path(test::temp_dir()) / name;
  fs::create_directories(dir);
  const fs::path out = dir / "out.jsonl", err = dir / "err.txt";
  const int port = free_port();
  const std::string endpoint = "127.0.0.1:" + std::to_string(port);
  std::vector<std::string> args = {LIDARQ_CLI, "monitor", "--backend", "cpu", "--udp", endpoint,
                                   "--meta", test::data_path(kMeta), "--stale-after", "0.5",
                                   "--duration", "20", "--exit-when-stale"};
  args.insert(args.end(), monitor_args.begin(), monitor_args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&files, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (rc != 0) {
    ADD_FAILURE() << "cannot start the monitor";
    return run;
  }
  // Until it listens (at most 10 s).
  const auto listen_by = Clock::now() + std::chrono::seconds(10);
  while (slurp(err).find("listening") == std::string::npos && Clock::now() < listen_by)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto sent = test::run_cli("replay-udp " + test::data_path(kCapture) + " --to " + endpoint +
                                  " " + replay_args);
  EXPECT_EQ(sent.exit_code, 0) << sent.err;
  // Until it exits at the stale state (at most 20 s; then it is stopped).
  int status = 0;
  const auto exit_by = Clock::now() + std::chrono::seconds(20);
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (Clock::now() > exit_by) {
      ::kill(pid, SIGTERM);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "the monitor did not stop at the stale state";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.lines = json_lines(slurp(out));
  run.err = slurp(err);
  return run;
}

std::vector<Json> of_type(const std::vector<Json>& lines, const std::string& type) {
  std::vector<Json> out;
  for (const auto& l : lines)
    if (l["type"] == type) out.push_back(l);
  return out;
}

TEST(LiveUdp, ReplayedCaptureScoresAsTheOfflineReadThenGoesStale) {
  if (!fs::exists(test::data_path(kCapture))) GTEST_SKIP() << "no " << test::data_path(kCapture);
  const auto offline = test::run_cli("score --backend cpu " + test::data_path(kCapture));
  ASSERT_EQ(offline.exit_code, 0) << offline.err;
  const auto expected = json_lines(offline.out);
  ASSERT_EQ(expected.size(), 3u);

  const MonitorRun live = run_live("clean", "");
  EXPECT_EQ(live.exit_code, 0) << live.err;
  const auto frames = of_type(live.lines, "frame");
  ASSERT_EQ(frames.size(), expected.size()) << live.err;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i]["frame_index"], expected[i]["frame_index"]);
    EXPECT_NEAR(frames[i]["score"].get<double>(), expected[i]["score"].get<double>(), 1e-6);
    EXPECT_NEAR(frames[i]["timestamp"].get<double>(), expected[i]["timestamp"].get<double>(), 1e-9);
    EXPECT_EQ(frames[i]["completeness"], expected[i]["completeness"]);
  }
  const auto states = of_type(live.lines, "state");
  ASSERT_FALSE(states.empty());
  EXPECT_EQ(states.back()["to"], "stale");
}

TEST(LiveUdp, DroppedReorderedAndJunkPacketsAreMarkedAndTheMonitorGoesOn) {
  if (!fs::exists(test::data_path(kCapture))) GTEST_SKIP() << "no " << test::data_path(kCapture);
  const MonitorRun live = run_live("lossy", "--drop 0.05 --reorder 0.05 --junk 0.05 --seed 7");
  EXPECT_EQ(live.exit_code, 0) << live.err;
  const auto frames = of_type(live.lines, "frame");
  ASSERT_GE(frames.size(), 2u) << live.err;
  int marked = 0;
  for (const auto& f : frames) {
    EXPECT_EQ(f["status"], "ok");
    if (f["completeness"]["complete"] == false && !f["warnings"].empty()) ++marked;
  }
  EXPECT_GE(marked, 1);
  const auto states = of_type(live.lines, "state");
  ASSERT_FALSE(states.empty());
  EXPECT_EQ(states.back()["to"], "stale");
}

// With a threshold the live records carry the verdict as `lidarq score`'s do, and each state
// line its DiagnosticStatus level and where the trouble is. The capture's frames score 0.5616,
// 0.5668 and 0.5565: a threshold of 0.559 judges the third anomalous (level 2 ERROR), and as
// the debounce's T_enter it needs three low frames, so the state stays nominal until stale.
TEST(LiveUdp, AThresholdJudgesEachFrameAndStateLinesCarryTheirLevel) {
  if (!fs::exists(test::data_path(kCapture))) GTEST_SKIP() << "no " << test::data_path(kCapture);
  const MonitorRun live = run_live("verdicts", "", {"--threshold", "0.559"});
  EXPECT_EQ(live.exit_code, 0) << live.err;
  const auto frames = of_type(live.lines, "frame");
  ASSERT_EQ(frames.size(), 3u) << live.err;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i]["threshold"], 0.559);
    EXPECT_EQ(frames[i]["anomalous"], i == 2) << frames[i];
    EXPECT_EQ(frames[i]["level"], i == 2 ? 2 : 0) << frames[i];
  }
  const auto states = of_type(live.lines, "state");
  ASSERT_EQ(states.size(), 2u) << live.err;
  EXPECT_EQ(states[0]["to"], "nominal");
  EXPECT_EQ(states[0]["level"], 0);
  EXPECT_EQ(states[0]["level_name"], "OK");
  EXPECT_TRUE(states[0]["trouble"].is_string()) << states[0];
  EXPECT_EQ(states[0]["frame_level"], 0);
  EXPECT_EQ(states[1]["to"], "stale");
  EXPECT_EQ(states[1]["level"], 3);
  EXPECT_EQ(states[1]["level_name"], "STALE");
}

}  // namespace
}  // namespace lidarq
