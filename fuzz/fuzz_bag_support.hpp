#pragma once
// What the container targets share: a reader opened on the input, turned into a source of its
// only PointCloud2 topic, read to the end (a seek on the way) into one recycled frame; every
// error one line; every frame consistent.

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
  // Into one frame, as a long stream is read: each message decodes into what the one before
  // left (next() is next_into on a fresh frame).
  SourceFrame frame;
  for (int i = 0; i < 64; ++i) {
    if (i == 1) {
      // A seek from the second frame on: the index's counts are input too.
      auto skipped = (*source)->skip_to(3);
      if (!skipped) require_one_line(skipped.error().message);
    }
    auto got = (*source)->next_into(frame);
    if (got && !*got) break;
    if (got) {
      require_consistent(std::get<PointCloud>(frame.frame));
    } else {
      require_one_line(got.error().message);
      LIDARQ_FUZZ_REQUIRE((*source)->last_error().has_value());
      if ((*source)->last_error()->fatal) break;
    }
  }
}

}  // namespace lidarq::fuzz
