// SlotRing (lidarq/slot_ring.hpp): a FIFO in order through wrap-around and growth, whose popped
// slots keep their contents' memory for the next push.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "lidarq/slot_ring.hpp"

namespace lidarq {
namespace {

// Pushes and pops interleaved so the ring wraps, then grows while wrapped (head past slot 0):
// the elements still come out in push order.
TEST(SlotRing, KeepsOrderThroughWrapAroundAndGrowth) {
  SlotRing<int> ring;
  EXPECT_TRUE(ring.empty());
  int next_in = 0, next_out = 0;
  auto push = [&] { ring.push() = next_in++; };
  auto pop = [&] {
    ASSERT_FALSE(ring.empty());
    EXPECT_EQ(ring.front(), next_out++);
    ring.pop();
  };
  for (int i = 0; i < 3; ++i) push();
  EXPECT_EQ(ring.slots(), 3u);
  pop();
  pop();
  push();
  push();  // wrapped: the queue is slots 2, 0, 1
  EXPECT_EQ(ring.slots(), 3u);
  EXPECT_EQ(ring.back(), next_in - 1);
  push();  // full while wrapped: grows
  EXPECT_EQ(ring.slots(), 4u);
  ASSERT_EQ(ring.size(), 4u);
  for (std::size_t i = 0; i < ring.size(); ++i) EXPECT_EQ(ring[i], next_out + static_cast<int>(i));
  while (!ring.empty()) pop();
  EXPECT_EQ(next_out, next_in);
}

// A popped slot is handed out again by the next push with what it held: its string's memory
// is reused, and a stream that never holds more elements adds no slot.
TEST(SlotRing, APushReusesThePoppedSlotsMemory) {
  SlotRing<std::string> ring;
  ring.push().assign(100, 'x');
  const char* memory = ring.front().data();
  ring.pop();
  for (int i = 0; i < 10; ++i) {
    std::string& s = ring.push();
    EXPECT_EQ(s.data(), memory);
    s.assign(50, 'y');  // overwritten in the capacity it has
    ring.pop();
  }
  EXPECT_EQ(ring.slots(), 1u);
}

}  // namespace
}  // namespace lidarq
