#pragma once
// What the container targets share: a reader opened on the input, turned into a source of its
// only PointCloud2 topic, read to the end (a seek on the way); every error one line; every frame
// consistent.

#include <memory>

#include "fuzz_support.hpp"
#include "io/ros/bag_source.hpp"

namespace lidarq::fuzz {

inline void read_bag(Result<std::unique_ptr<ros::MessageReader>> reader, const std::string& path) {
  if (!reader) {
    require_one_line(reader.error().message);
    return;
  }
  BagOptions options;
  options.summary_only = true;  // inputs with several cloud topics still reach summary_json
  auto source = ros::make_bag_source(std::move(reader).value(), path, options);
  if (!source) {
    require_one_line(source.error().message);
    return;
  }
  auto summary = (*source)->summary_json();
  if (!summary) require_one_line(summary.error().message);
  for (int i = 0; i < 64; ++i) {
    if (i == 1) {
      // A seek from the second frame on: the index's counts are input too.
      auto skipped = (*source)->skip_to(3);
      if (!skipped) require_one_line(skipped.error().message);
    }
    auto frame = (*source)->next();
    if (!frame) break;
    if (frame->ok()) {
      require_consistent(std::get<PointCloud>((*frame)->frame));
    } else {
      require_one_line(frame->error().message);
      LIDARQ_FUZZ_REQUIRE((*source)->last_error().has_value());
    }
  }
}

}  // namespace lidarq::fuzz
