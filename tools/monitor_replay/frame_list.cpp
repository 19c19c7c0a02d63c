// Listing a drive's frames and reading RADIATE-style timestamps ("Frame: 000018 Time: 1574859771.700975000").

#include "frame_list.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "lidarq/quote_bytes.hpp"

namespace lidarq::replay {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool is_frame_file(const fs::path& p, const std::string& wanted) {
  const std::string ext = lower(p.extension().string());
  if (!wanted.empty()) return ext == wanted;
  return ext == ".bin" || ext == ".csv" || ext == ".npy" || ext == ".pcd" || ext == ".ply";
}

// The frame name: "000018" for "000018.csv", "n008-...pcd" for "n008-....pcd.bin".
std::string frame_name(const fs::path& p) { return p.stem().string(); }

Result<std::map<std::string, double>> read_timestamps(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io, path + ": cannot open the timestamp file");
  std::map<std::string, double> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream s(line);
    std::string frame_key, name, time_key;
    double t = 0.0;
    if (!(s >> frame_key >> name >> time_key >> t) || frame_key != "Frame:" || time_key != "Time:")
      return fail(Errc::parse, fmt::format("{}:{}: expected 'Frame: NAME Time: SECONDS', got '{}'",
                                           quote_bytes(path), line_no, quote_bytes(line, kQuotedBytes)));
    if (!out.emplace(name, t).second)
      return fail(Errc::parse, fmt::format("{}:{}: frame {} listed twice", quote_bytes(path),
                                           line_no, quote_bytes(name, kQuotedBytes)));
  }
  return out;
}

}  // namespace

Result<std::vector<TimedFrame>> list_frames(const std::string& dir, const std::string& ext,
                                            const std::string& timestamps, double rate_hz) {
  std::string wanted = lower(ext);
  if (!wanted.empty() && wanted[0] != '.') wanted.insert(wanted.begin(), '.');
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return fail(Errc::io, dir + ": not a directory");
  fs::path frames_dir = dir;
  std::string ts_path = timestamps;
  if (fs::is_directory(fs::path(dir) / "velo_lidar", ec)) {
    frames_dir = fs::path(dir) / "velo_lidar";
    if (ts_path.empty() && fs::exists(fs::path(dir) / "velo_lidar.txt", ec))
      ts_path = (fs::path(dir) / "velo_lidar.txt").string();
  }

  std::vector<TimedFrame> frames;
  for (const auto& entry : fs::directory_iterator(frames_dir, ec)) {
    if (!entry.is_regular_file() || !is_frame_file(entry.path(), wanted)) continue;
    if (!ts_path.empty() && fs::equivalent(entry.path(), ts_path, ec)) continue;
    frames.push_back({entry.path().string(), frame_name(entry.path()), 0.0});
  }
  if (ec) return fail(Errc::io, fmt::format("{}: {}", frames_dir.string(), ec.message()));
  if (frames.empty()) return fail(Errc::io, frames_dir.string() + ": no frame files" + (wanted.empty() ? std::string() : " ending " + wanted));
  std::sort(frames.begin(), frames.end(),
            [](const TimedFrame& a, const TimedFrame& b) { return a.path < b.path; });

  if (ts_path.empty()) {
    for (std::size_t i = 0; i < frames.size(); ++i) frames[i].timestamp = i / rate_hz;
    return frames;
  }
  auto times = read_timestamps(ts_path);
  if (!times) return times.error();
  for (auto& f : frames) {
    auto it = times->find(f.name);
    if (it == times->end())
      return fail(Errc::parse, fmt::format("{}: no timestamp for frame {} in {}", quote_bytes(f.path),
                                           quote_bytes(f.name), quote_bytes(ts_path)));
    f.timestamp = it->second;
  }
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i].timestamp < frames[i - 1].timestamp)
      return fail(Errc::parse, fmt::format("{}: frame {} is timed before frame {}", quote_bytes(ts_path),
                                           quote_bytes(frames[i].name), quote_bytes(frames[i - 1].name)));
  return frames;
}

}  // namespace lidarq::replay
