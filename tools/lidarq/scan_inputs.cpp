#include "scan_inputs.hpp"

#include "lidarq/frame_source.hpp"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>


namespace lidarq::cli {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Status add_directory(const fs::path& dir, bool recursive, std::vector<std::string>& out) {
  std::vector<std::string> found;
  std::error_code ec;
  auto collect = [&](const fs::directory_entry& e) {
    if (e.is_regular_file(ec) && is_frame_file(e.path().string())) found.push_back(e.path().string());
  };
  if (recursive) {
    for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
      collect(*it);
  } else {
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) collect(*it);
  }
  if (ec) return fail(Errc::io, fmt::format("{}: cannot list: {}", dir.string(), ec.message()));
  if (found.empty())
    return fail(Errc::invalid_argument,
                fmt::format("{}: no frame files (.bin .csv .txt .pcd .ply .npy){}", dir.string(),
                            recursive ? "" : "; --recursive to look in subdirectories"));
  std::sort(found.begin(), found.end());
  out.insert(out.end(), found.begin(), found.end());
  return {};
}

}  // namespace

bool is_frame_file(const std::string& path) {
  const std::string ext = lower(fs::path(path).extension().string());
  return ext == ".bin" || ext == ".csv" || ext == ".txt" || ext == ".pcd" || ext == ".ply" ||
         ext == ".npy" || is_container_file(path);  // captures and bags: many frames each
}

Result<std::vector<std::string>> expand_inputs(const std::vector<std::string>& args,
                                               const std::string& files_from, bool recursive) {
  std::vector<std::string> out;
  for (const auto& a : args) {
    std::error_code ec;
    if (fs::is_directory(a, ec))
      LIDARQ_TRY(add_directory(a, recursive, out));
    else
      out.push_back(a);
  }
  if (!files_from.empty()) {
    std::ifstream file;
    if (files_from != "-") {
      file.open(files_from);
      if (!file) return fail(Errc::io, files_from + ": cannot open");
    }
    std::istream& in = files_from == "-" ? std::cin : file;
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (!line.empty()) out.push_back(line);
    }
  }
  if (out.empty()) return fail(Errc::invalid_argument, "no frames to scan");
  return out;
}

Result<std::vector<double>> read_timestamps(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io, path + ": cannot open");
  std::vector<double> out;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    const auto last = line.find_last_not_of(" \t\r");
    if (last == std::string::npos) continue;
    const auto first = line.find_last_of(" \t", last);
    const std::string word = line.substr(first == std::string::npos ? 0 : first + 1,
                                         last - (first == std::string::npos ? 0 : first + 1) + 1);
    double value = 0;
    auto [end, err] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (err != std::errc{} || end != word.data() + word.size())
      return fail(Errc::parse, fmt::format("{}: line {}: '{}' is not a timestamp", path, line_no, word));
    out.push_back(value);
  }
  return out;
}

Result<std::vector<ScanInput>> make_sequence(const std::vector<std::string>& paths,
                                             const std::vector<double>& timestamps, int every) {
  if (every < 1) return fail(Errc::invalid_argument, fmt::format("--every {} is not >= 1", every));
  if (!timestamps.empty() && timestamps.size() != paths.size())
    return fail(Errc::invalid_argument,
                fmt::format("--timestamps has {} timestamps for {} frames", timestamps.size(),
                            paths.size()));
  std::vector<ScanInput> out;
  for (std::size_t i = 0; i < paths.size(); i += static_cast<std::size_t>(every)) {
    ScanInput s{paths[i], static_cast<int>(i), std::nullopt};
    if (!timestamps.empty()) s.timestamp = timestamps[i];
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace lidarq::cli
