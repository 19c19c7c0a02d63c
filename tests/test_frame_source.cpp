// open_frame_source: a plain frame file is a source of exactly one frame, read as read_frame
// reads it; containers are recognised by name; errors name the file.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <variant>

#include "lidarq/frame_source.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;

TEST(FrameSource, PlainFileIsOneFrameEqualToReadFrame) {
  const fs::path dir = fs::temp_directory_path() / "lidarq_frame_source_plain";
  fs::create_directories(dir);
  const std::string path = (dir / "f.csv").string();
  PointCloud cloud;
  cloud.push_back(1.f, 2.f, 0.5f, 0.25f);
  cloud.push_back(-3.f, 1.f, -0.5f, 0.75f);
  ASSERT_TRUE(write_csv(path, cloud).ok());

  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok()) << source.error().message;
  EXPECT_EQ((*source)->kind(), "frame-file");
  auto first = (*source)->next();
  ASSERT_TRUE(first.has_value());
  ASSERT_TRUE(first->ok());
  EXPECT_EQ((*first)->frame_index, 0);
  EXPECT_FALSE((*first)->timestamp.has_value());
  const auto& got = std::get<PointCloud>((*first)->frame);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got.x[1], -3.f);
  EXPECT_EQ(got.intensity[0], 0.25f);
  EXPECT_FALSE((*source)->next().has_value()) << "a plain file holds one frame";
  auto summary = (*source)->summary_json();
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(*summary, "{\"kind\": \"frame-file\"}");
  fs::remove_all(dir);
}

TEST(FrameSource, MissingFileIsAnErrorNamingItAndEndsTheSource) {
  auto source = open_frame_source("/nonexistent/lidarq/x.bin", default_frame_setup());
  ASSERT_TRUE(source.ok());
  auto first = (*source)->next();
  ASSERT_TRUE(first.has_value());
  ASSERT_FALSE(first->ok());
  EXPECT_NE(first->error().message.find("/nonexistent/lidarq/x.bin"), std::string::npos);
  ASSERT_TRUE((*source)->last_error().has_value());
  EXPECT_TRUE((*source)->last_error()->fatal);
  EXPECT_FALSE((*source)->next().has_value());
}

TEST(FrameSource, SkipPastTheEndSaysHowManyFramesThereAre) {
  const fs::path dir = fs::temp_directory_path() / "lidarq_frame_source_skip";
  fs::create_directories(dir);
  const std::string path = (dir / "f.csv").string();
  PointCloud cloud;
  cloud.push_back(1.f, 2.f, 0.5f, 0.25f);
  ASSERT_TRUE(write_csv(path, cloud).ok());
  auto source = open_frame_source(path, default_frame_setup());
  ASSERT_TRUE(source.ok());
  auto skipped = (*source)->skip_to(3);
  ASSERT_FALSE(skipped.ok());
  EXPECT_NE(skipped.error().message.find("has 1 frames"), std::string::npos)
      << skipped.error().message;
  fs::remove_all(dir);
}

TEST(FrameSource, ContainersAreRecognisedByName) {
  EXPECT_TRUE(is_container_file("a.pcap"));
  EXPECT_TRUE(is_container_file("a.PCAPNG"));
  EXPECT_TRUE(is_container_file("run.bag"));
  EXPECT_TRUE(is_container_file("run.mcap"));
  EXPECT_TRUE(is_container_file("run_0.db3"));
  EXPECT_FALSE(is_container_file("000000.bin"));
  EXPECT_FALSE(is_container_file("x.pcd"));
}

}  // namespace
}  // namespace lidarq
