#include <fmt/format.h>

#include "io/file_bytes.hpp"
#include "io/scalar.hpp"
#include "lidarq/labels.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

Result<std::vector<uint32_t>> read_labels(const std::string& path) {
  auto bytes = io::read_file(path);
  if (!bytes) return bytes.error();
  if (bytes->size() % 4 != 0)
    return fail(Errc::parse, fmt::format("{}: size {} bytes is not a multiple of 4 (uint32 labels)",
                                         quote_bytes(path), bytes->size()));
  std::vector<uint32_t> labels(bytes->size() / 4);
  for (std::size_t i = 0; i < labels.size(); ++i)
    labels[i] = io::detail::load_raw<uint32_t>(bytes->data() + 4 * i, false) & 0xFFFFu;
  return labels;
}

Status attach_labels(PointCloud& cloud, const std::string& label_path) {
  auto labels = read_labels(label_path);
  if (!labels) return labels.error();
  if (labels->size() != cloud.size())
    return fail(Errc::invalid_argument,
                fmt::format("{}: {} labels for {} points", quote_bytes(label_path), labels->size(),
                            cloud.size()));
  cloud.label = std::move(labels).value();
  return {};
}

}  // namespace lidarq
