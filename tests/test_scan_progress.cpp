// scan's progress line: frames of plain files counted against the inputs; frames of captures
// and bags (whose count is known only once they are read) counted as they come, with the
// inputs done of all.

#include <gtest/gtest.h>

#include <string>

#include "scan_progress.hpp"

namespace lidarq::cli {
namespace {

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

TEST(ScanProgress, PlainFilesCountFramesOfTheTotal) {
  Progress p(3, 0);
  EXPECT_TRUE(starts_with(p.status_text(), "0/3 frames  ")) << p.status_text();
  p.frame_done();
  p.frame_done();
  EXPECT_TRUE(starts_with(p.status_text(), "2/3 frames  ")) << p.status_text();
}

TEST(ScanProgress, ContainerFramesAreCountedAndTheInputsShown) {
  // Two inputs: a capture of 4 frames, then a plain file.
  Progress p(2, 0, 1);
  EXPECT_TRUE(starts_with(p.status_text(), "0 frames  0/2 inputs  ")) << p.status_text();
  for (int k = 0; k < 4; ++k) p.frame_done(true);
  const std::string during = p.status_text();
  EXPECT_TRUE(starts_with(during, "4 frames  0/2 inputs  ")) << during;
  EXPECT_NE(during.find("ETA ?"), std::string::npos) << "no input done: no pace yet: " << during;
  p.container_done();
  EXPECT_TRUE(starts_with(p.status_text(), "4 frames  1/2 inputs  ")) << p.status_text();
  p.frame_done();
  EXPECT_TRUE(starts_with(p.status_text(), "5 frames  2/2 inputs  ")) << p.status_text();
}

}  // namespace
}  // namespace lidarq::cli
