// scan's reader side (tools/lidarq/scan_prefetch.*, container_prefetch.*): however many
// reader threads and however deep the queue (next()'s caller reading with them while it
// waits), frames come out in input order and each is what reading the inputs in turn on one
// thread gives, failures included, in their places; a prefetcher destroyed mid-sequence
// joins its readers. Run under ThreadSanitizer by tools/tsan.sh.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "lidarq/frame_reader.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "container_prefetch.hpp"
#include "scan_prefetch.hpp"
#include "support/bag_fixtures.hpp"
#include "support/test_env.hpp"

namespace lidarq::cli {
namespace {

// Clouds of different sizes in the hdl64 field of view, and among them a file that fails to
// read (a .bin whose size is no multiple of a point) and one of no known format.
std::vector<ScanInput> make_inputs() {
  std::vector<ScanInput> inputs;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> az(-3.1f, 3.1f), el(-0.4f, 0.03f), range(2.0f, 60.0f);
  for (int k = 0; k < 14; ++k) {
    std::string path = test::fixture("prefetch_" + std::to_string(k) + ".bin");
    if (k == 4) {
      std::ofstream(path, std::ios::binary) << "seven b";
    } else if (k == 9) {
      path = test::fixture("prefetch_9.unknown");
      std::ofstream(path) << "not a frame\n";
    } else {
      PointCloud c;
      const int n = 2000 + 700 * k;
      for (int i = 0; i < n; ++i) {
        const float a = az(rng), e = el(rng), r = range(rng);
        c.x.push_back(r * std::cos(e) * std::cos(a));
        c.y.push_back(r * std::cos(e) * std::sin(a));
        c.z.push_back(r * std::sin(e));
        c.intensity.push_back(static_cast<float>(i % 97) / 97.0f);
      }
      c.has_intensity_field = true;
      EXPECT_TRUE(write_bin(path, c, BinFields::xyzi));
    }
    inputs.push_back({path, k, std::nullopt});
  }
  return inputs;
}

struct Seen {
  std::string path;
  bool ok = false;
  std::string error;
  std::vector<float> range, intensity;
  uint64_t points_used = 0;
  std::size_t warnings = 0;
};

// What the prefetcher hands out, in order, every frame given back once looked at.
std::vector<Seen> drain(FramePrefetcher& frames) {
  std::vector<Seen> out;
  while (auto p = frames.next()) {
    Seen s{p->input->path};
    s.ok = p->frame.ok();
    if (s.ok) {
      s.range = p->frame->image.range;
      s.intensity = p->frame->image.intensity;
      s.points_used = p->frame->stats.points_used;
      s.warnings = p->frame->warnings.size();
    } else {
      s.error = p->frame.error().message;
    }
    out.push_back(std::move(s));
    frames.recycle(std::move(*p));
  }
  return out;
}

TEST(ScanPrefetch, AnyReadersAndDepthGiveTheFramesOfOneReaderInInputOrder) {
  const std::vector<ScanInput> inputs = make_inputs();
  const FrameSetup& setup = default_frame_setup();
  // The reference: one FrameReader reading every input in turn, no thread.
  std::vector<Seen> want;
  {
    FrameReader reader(setup, 1);
    for (const ScanInput& in : inputs) {
      SetupFrame f;
      Seen s{in.path};
      auto ok = reader.load(in.path, f);
      s.ok = ok.ok();
      if (s.ok) {
        s.range = f.image.range;
        s.intensity = f.image.intensity;
        s.points_used = f.stats.points_used;
        s.warnings = f.warnings.size();
      } else {
        s.error = ok.error().message;
      }
      want.push_back(std::move(s));
    }
  }
  ASSERT_FALSE(want[4].ok);
  ASSERT_FALSE(want[9].ok);
  ASSERT_TRUE(want[0].ok && want[13].ok);
  for (int depth : {0, 1, 2, 5}) {
    for (int readers : {1, 2, 3}) {
      FramePrefetcher frames(inputs, setup, depth, false, readers);
      const std::vector<Seen> got = drain(frames);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t i = 0; i < want.size(); ++i) {
        const std::string what = "depth " + std::to_string(depth) + ", readers " +
                                 std::to_string(readers) + ", input " + std::to_string(i);
        EXPECT_EQ(got[i].path, want[i].path) << what;
        ASSERT_EQ(got[i].ok, want[i].ok) << what;
        EXPECT_EQ(got[i].error, want[i].error) << what;
        EXPECT_EQ(got[i].range, want[i].range) << what;
        EXPECT_EQ(got[i].intensity, want[i].intensity) << what;
        EXPECT_EQ(got[i].points_used, want[i].points_used) << what;
        EXPECT_EQ(got[i].warnings, want[i].warnings) << what;
      }
    }
  }
}

TEST(ScanPrefetch, DestroyedMidSequenceJoinsItsReaders) {
  const std::vector<ScanInput> inputs = make_inputs();
  for (int readers : {1, 2, 4}) {
    FramePrefetcher frames(inputs, default_frame_setup(), 4, false, readers);
    auto first = frames.next();
    ASSERT_TRUE(first);
    EXPECT_EQ(first->input, &inputs[0]);
    auto second = frames.next();
    ASSERT_TRUE(second);
    EXPECT_EQ(second->input, &inputs[1]);
    // Not recycled, not drained: the destructor stops readers that wait for room and readers
    // that are loading.
  }
}

// An MCAP recording of `n` synthetic clouds of different sizes on /points (zstd chunks of two).
std::string synthetic_mcap(int n) {
  std::vector<test::BagRecord> records;
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> az(-3.1f, 3.1f), el(-0.4f, 0.03f), range(2.0f, 60.0f);
  for (int k = 0; k < n; ++k) {
    PointCloud c;
    for (int i = 0; i < 1500 + 400 * k; ++i) {
      const float a = az(rng), e = el(rng), r = range(rng);
      c.x.push_back(r * std::cos(e) * std::cos(a));
      c.y.push_back(r * std::cos(e) * std::sin(a));
      c.z.push_back(r * std::sin(e));
      c.intensity.push_back(static_cast<float>(i % 61));
    }
    c.has_intensity_field = true;
    const int64_t t = test::stamp_of(k);
    auto m = test::cloud2_of(c, static_cast<int32_t>(t / 1000000000), t % 1000000000);
    records.push_back({"/points", "sensor_msgs/msg/PointCloud2", t, test::serialize_cdr(m)});
  }
  return test::write_mcap("container_prefetch.mcap", records, {});
}

struct SeenFrame {
  int64_t index = 0;
  bool ok = false;
  std::vector<float> range;
  bool operator==(const SeenFrame&) const = default;
};

SeenFrame seen(const InputFrame& f) {
  SeenFrame s{f.frame_index, f.image.ok()};
  if (s.ok) s.range = f.image->image.range;
  return s;
}

TEST(ContainerPrefetch, GivesTheFramesForEachFrameGivesInOrderSkippingTheDoneOnes) {
  const std::string path = synthetic_mcap(9);
  const FrameSetup& setup = default_frame_setup();
  const SourceOptions options;
  auto odd = [](const InputFrame& f) { return f.frame_index % 2 == 1; };
  for (const int64_t first : {0, 4}) {
    std::vector<SeenFrame> want;
    for_each_frame(path, setup, options, first, [&](InputFrame& f) {
      if (!odd(f)) want.push_back(seen(f));
      return true;
    });
    ASSERT_EQ(want.size(), first == 0 ? 5u : 3u);
    for (std::size_t depth : {1u, 2u, 5u}) {
      ContainerFrames frames(path, setup, options, first, depth, odd);
      std::vector<SeenFrame> got;
      while (auto f = frames.next()) got.push_back(seen(*f));
      EXPECT_EQ(got, want) << "depth " << depth << ", from frame " << first;
    }
  }
}

TEST(ContainerPrefetch, StopsWhenToldEvenWhilePassingOverDoneFrames) {
  // Every frame done (skipped) and a stop after the third is asked about: the reader stops
  // there, rather than reading the whole container to find a frame to give.
  const std::string path = synthetic_mcap(9);
  std::atomic<int> asked{0};
  int64_t last_seen = -1;
  ContainerFrames frames(
      path, default_frame_setup(), SourceOptions{}, 0, 2,
      [&](const InputFrame& f) {
        last_seen = f.frame_index;
        return true;
      },
      [&] { return ++asked <= 3; });
  EXPECT_FALSE(frames.next());
  EXPECT_EQ(asked.load(), 4);
  EXPECT_EQ(last_seen, 2) << "frames 0..2 passed over, the fourth never looked at";
}

TEST(ContainerPrefetch, DestroyedMidContainerJoinsItsReader) {
  const std::string path = synthetic_mcap(9);
  for (std::size_t depth : {1u, 3u}) {
    ContainerFrames frames(path, default_frame_setup(), SourceOptions{}, 0, depth, nullptr);
    auto f = frames.next();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->frame_index, 0);
    // The reader is blocked on a full queue or reading the next frame: the destructor stops it.
  }
}

}  // namespace
}  // namespace lidarq::cli
