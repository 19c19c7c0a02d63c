#include "frame_loader.hpp"

#include <algorithm>
#include <filesystem>

namespace lidarq::cli {

namespace fs = std::filesystem;

Result<FrameSetup> resolve_frame_inputs(FrameInputOptions& o,
                                        const std::vector<std::string>& paths, GridCheck grid) {
  const SetupCli& cli = o.setup;
  if (!cli.config.empty()) LIDARQ_TRY(apply_config_file(*cli.app, cli.config));
  auto request = setup_request(cli);
  if (!request) return request.error();
  auto setup = make_frame_setup(*request);
  if (!setup) return setup.error();
  const bool grid_now = grid == GridCheck::up_front &&
                        !std::all_of(paths.begin(), paths.end(), is_range_image_file);
  if (grid_now) LIDARQ_TRY(check_grid(*setup));
  return setup;
}

Result<FrameSetup> resolve_scoring_options(ScoringOptions& o,
                                           const std::vector<std::string>& paths,
                                           GridCheck grid) {
  return resolve_frame_inputs(o, paths, grid);
}

bool is_range_image_file(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".npy";
}

Json setup_json(const FrameSetup& setup) { return Json::parse(to_json(setup)); }

std::map<uint32_t, uint64_t> label_counts(const PointCloud& cloud) {
  std::map<uint32_t, uint64_t> counts;
  for (uint32_t l : cloud.label) ++counts[l];
  return counts;
}

void add_label_counts(Json& record, const PointCloud& cloud) {
  if (!cloud.has_labels()) return;
  Json counts = Json::object();
  for (const auto& [cls, n] : label_counts(cloud)) counts[std::to_string(cls)] = n;
  record["labels"] = std::move(counts);
}

}  // namespace lidarq::cli
