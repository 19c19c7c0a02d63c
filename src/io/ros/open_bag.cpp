// Which reader a ROS recording gets: by its first bytes, so a misnamed file is still read by
// what it is, and a file that is none of them is one error naming it.

#include "io/ros/open_bag.hpp"

#include <filesystem>

#include <fmt/format.h>

#include "io/ros/input_file.hpp"
#include "io/ros/mcap.hpp"
#include "io/ros/ros1_bag.hpp"
#include "io/ros/rosbag2_sqlite.hpp"
#include "io/ros/split_bag.hpp"

namespace lidarq::ros {

namespace {

bool named_as_bag(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".bag" || ext == ".mcap" || ext == ".db3";
}

Result<std::unique_ptr<MessageReader>> open_reader(const std::string& path) {
  auto file = InputFile::open(path);
  if (!file) return file.error();
  std::string head;
  (void)file->read_at(0, std::min<uint64_t>(16, file->size()), head);
  if (is_ros1_bag(head)) return open_ros1_bag(path);
  if (head.substr(0, kMcapMagic.size()) == kMcapMagic) return open_mcap(path);
  if (is_sqlite(head)) return open_rosbag2_sqlite(path);
  return fail(Errc::parse, "not a ROS 1 bag, an MCAP file or a rosbag2 SQLite database");
}

/// A rosbag2 folder of several storage files: one source, its frames numbered across them.
Result<std::unique_ptr<FrameSource>> open_split(const std::string& dir,
                                                const std::vector<std::string>& files,
                                                const BagOptions& options) {
  std::vector<std::pair<std::string, std::unique_ptr<MessageReader>>> readers;
  for (const auto& f : files) {
    auto reader = open_reader(f);
    if (!reader) return reader.error().with_context(f);
    readers.emplace_back(f, std::move(reader).value());
  }
  return make_bag_source(split_bag_reader(std::move(readers)), dir, options);
}

}  // namespace

std::optional<Result<std::unique_ptr<FrameSource>>> open_bag_source(const std::string& path,
                                                                    const BagOptions& options) {
  std::error_code ec;
  std::string file = path;
  if (std::filesystem::is_directory(path, ec)) {
    if (!std::filesystem::is_regular_file(std::filesystem::path(path) / "metadata.yaml", ec))
      return std::nullopt;
    auto files = rosbag2_files(path);
    if (!files) return Result<std::unique_ptr<FrameSource>>(files.error().with_context(path));
    if (files->size() > 1) return open_split(path, *files, options);
    file = files->front();
  } else if (!named_as_bag(path)) {
    return std::nullopt;
  }
  auto reader = open_reader(file);
  if (!reader) return Result<std::unique_ptr<FrameSource>>(reader.error().with_context(file));
  return make_bag_source(std::move(reader).value(), file, options);
}

}  // namespace lidarq::ros
