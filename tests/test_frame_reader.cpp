// FrameReader (lidarq/frame_reader.hpp) gives what load_frame gives, and in steady state reads
// and projects a frame without one allocation: this binary links the benchmark's counting
// operator new (bench/alloc_counter.cpp, tests/CMakeLists.txt) to count them.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "bench/alloc_counter.hpp"
#include "lidarq/frame_reader.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/scorer.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

std::vector<std::string> kitti_frames() {
  std::vector<std::string> out;
  for (int i = 0; i < 6; ++i) out.push_back(test::data_path("kitti_hdl64/00000" + std::to_string(i) + ".bin"));
  return out;
}

void expect_same(const SetupFrame& got, const SetupFrame& want, const std::string& what) {
  EXPECT_EQ(got.image.range, want.image.range) << what;
  EXPECT_EQ(got.image.intensity, want.image.intensity) << what;
  EXPECT_EQ(got.image.rows(), want.image.rows()) << what;
  EXPECT_EQ(got.image.geometry.row_elevation_deg, want.image.geometry.row_elevation_deg) << what;
  EXPECT_EQ(got.stats.points_in, want.stats.points_in) << what;
  EXPECT_EQ(got.stats.points_used, want.stats.points_used) << what;
  EXPECT_EQ(got.stats.out_of_fov, want.stats.out_of_fov) << what;
  EXPECT_EQ(got.stats.invalid, want.stats.invalid) << what;
  EXPECT_EQ(got.stats.pixels_filled, want.stats.pixels_filled) << what;
  EXPECT_EQ(got.projected, want.projected) << what;
}

TEST(FrameReader, GivesWhatLoadFrameGivesForBinPcdBinAndNpy) {
  LIDARQ_REQUIRE_DATA();
  const FrameSetup& setup = default_frame_setup();
  std::vector<std::string> paths = kitti_frames();
  paths.push_back(test::data_path(
      "nuscenes_hdl32/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin"));
  auto first = load_frame(paths[0], setup);
  ASSERT_TRUE(first);
  const std::string npy = test::fixture("frame.npy");
  ASSERT_TRUE(write_npy(npy, first->image));
  paths.push_back(npy);
  paths.push_back(paths[1]);  // a cloud again after an image: the frame changes kind back
  FrameReader reader(setup);
  SetupFrame out;
  for (const std::string& path : paths) {
    auto want = load_frame(path, setup);
    ASSERT_TRUE(want) << path;
    ASSERT_TRUE(reader.load(path, out)) << path;
    expect_same(out, *want, path);
  }
  // Errors are load_frame's, word for word.
  for (const std::string& bad : {test::fixture("missing.bin"), test::temp_dir()}) {
    auto want = load_frame(bad, setup);
    auto got = reader.load(bad, out);
    ASSERT_FALSE(want);
    ASSERT_FALSE(got);
    EXPECT_EQ(got.error().message, want.error().message);
  }
}

TEST(FrameReader, ImageOfACloudIsFrameImages) {
  // A capture's or bag's frame (the fleet worker's): frame_image's image, statistics and
  // warnings on the reader's own projector, here of one thread.
  LIDARQ_REQUIRE_DATA();
  const FrameSetup& setup = default_frame_setup();
  FrameReader reader(setup, 1);
  SetupFrame out;
  for (const std::string& path : kitti_frames()) {
    auto frame = read_frame(path, setup);
    ASSERT_TRUE(frame) << path;
    const auto& cloud = std::get<PointCloud>(*frame);
    auto want = frame_image(cloud, setup);
    ASSERT_TRUE(want) << path;
    ASSERT_TRUE(reader.image_of(cloud, out)) << path;
    expect_same(out, *want, path);
    EXPECT_EQ(out.warnings.size(), want->warnings.size()) << path;
    EXPECT_FALSE(out.cloud) << path;
  }
}

using bench::allocation_count;
using bench::minor_page_faults;

TEST(FrameReader, SteadyStateFramesAllocateNothing) {
  LIDARQ_REQUIRE_DATA();
  const FrameSetup& setup = default_frame_setup();
  const std::vector<std::string> paths = kitti_frames();
  const std::string npy = test::fixture("steady.npy");
  {
    auto f = load_frame(paths[0], setup);
    ASSERT_TRUE(f);
    ASSERT_TRUE(write_npy(npy, f->image));
  }
  FrameReader reader(setup, 2);
  SetupFrame out;
  // The first pass grows every buffer to the largest frame; the second must not touch the
  // allocator (frames of different sizes, the thread pool, the image) nor fault in pages.
  for (const std::string& p : paths) ASSERT_TRUE(reader.load(p, out)) << p;
  const uint64_t before = allocation_count();
  const long faults = minor_page_faults();
  for (const std::string& p : paths) ASSERT_TRUE(reader.load(p, out)) << p;
  EXPECT_EQ(allocation_count() - before, 0u) << "allocations in " << paths.size() << " frames";
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  // Not under a sanitizer, whose runtime maps its shadow memory lazily: those faults are its
  // own, whatever the code under test does.
  EXPECT_EQ(minor_page_faults() - faults, 0) << "page faults in " << paths.size() << " frames";
#else
  (void)faults;
#endif

  FrameReader images(setup, 2);
  ASSERT_TRUE(images.load(npy, out));
  const uint64_t npy_before = allocation_count();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(images.load(npy, out));
  EXPECT_EQ(allocation_count() - npy_before, 0u) << "allocations in 3 .npy frames";
  EXPECT_FALSE(out.projected);
}

TEST(FrameReader, SteadyStatePcdFramesAllocateNothingInEveryEncoding) {
  LIDARQ_REQUIRE_DATA();
  const FrameSetup& setup = default_frame_setup();
  const std::vector<std::string> kitti = kitti_frames();
  // Three KITTI frames of different sizes in each encoding: a stream of PCD files whose
  // headers differ (WIDTH, POINTS) must still reuse every buffer, the header's included.
  for (PcdEncoding encoding :
       {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed}) {
    std::vector<std::string> paths;
    for (std::size_t i = 0; i < 3; ++i) {
      auto cloud = read_bin(kitti[i], BinFields::xyzi);
      ASSERT_TRUE(cloud);
      paths.push_back(test::fixture(std::string("steady_") + to_string(encoding) + "_" +
                                    std::to_string(i) + ".pcd"));
      ASSERT_TRUE(write_pcd(paths.back(), *cloud, encoding));
    }
    FrameReader reader(setup, 2);
    SetupFrame out;
    for (const std::string& p : paths) ASSERT_TRUE(reader.load(p, out)) << p;
    const uint64_t before = allocation_count();
    for (const std::string& p : paths) ASSERT_TRUE(reader.load(p, out)) << p;
    EXPECT_EQ(allocation_count() - before, 0u) << to_string(encoding) << ": allocations in "
                                               << paths.size() << " frames";
    // And what was read is the frame: the last one as load_frame gives it.
    auto want = load_frame(paths.back(), setup);
    ASSERT_TRUE(want);
    expect_same(out, *want, paths.back());
  }
}

TEST(FrameReader, SteadyStateScoresIntoAKeptResultAllocateNothing) {
  LIDARQ_REQUIRE_DATA();
  const FrameSetup& setup = default_frame_setup();
  std::vector<RangeImage> images;
  for (const std::string& p : kitti_frames()) {
    auto f = load_frame(p, setup);
    ASSERT_TRUE(f) << p;
    images.push_back(std::move(f->image));
  }
  auto log = std::make_shared<ValidationLog>();
  for (Backend backend : {Backend::cpu, Backend::vulkan}) {
    // Counted on a scorer without the validation layer, which is C++ and allocates through
    // this process's operator new on every call it checks; the results are then checked, with
    // the layer on, on a second scorer.
    {
      auto counted = make_scorer(backend);
      ASSERT_TRUE(counted) << to_string(backend);
      FrameScore kept;
      for (const RangeImage& im : images) ASSERT_TRUE((*counted)->score_into(im, setup.metric, kept));
      const uint64_t before = allocation_count();
      for (const RangeImage& im : images) ASSERT_TRUE((*counted)->score_into(im, setup.metric, kept));
      EXPECT_EQ(allocation_count() - before, 0u)
          << to_string(backend) << ": allocations in " << images.size() << " frames";
      // Through start/collect_into too (the host backends' tickets: a ring, and the caller's
      // old result scored into next), two frames apart as a pipeline runs them.
      auto start_collect = [&] {
        std::optional<Ticket> pending;
        for (const RangeImage& im : images) {
          auto t = (*counted)->start(im, setup.metric);
          ASSERT_TRUE(t) << t.error().message;
          if ((*counted)->max_in_flight() < 2 && !pending) {
            ASSERT_TRUE((*counted)->collect_into(*t, kept));
            continue;
          }
          if (pending) ASSERT_TRUE((*counted)->collect_into(*pending, kept));
          pending = *t;
        }
        if (pending) ASSERT_TRUE((*counted)->collect_into(*pending, kept));
      };
      start_collect();
      const uint64_t piped = allocation_count();
      start_collect();
      EXPECT_EQ(allocation_count() - piped, 0u)
          << to_string(backend) << ": allocations in " << images.size()
          << " frames through start/collect_into";
    }
    auto scorer = test::make_checked_scorer(backend, log);
    ASSERT_TRUE(scorer) << to_string(backend);
    FrameScore kept;
    for (const RangeImage& im : images) ASSERT_TRUE(scorer->score_into(im, setup.metric, kept));
    // The refilled result is the score, cell for cell (a stale cell or score would differ).
    auto want = scorer->score(images.back(), setup.metric);
    ASSERT_TRUE(want);
    EXPECT_EQ(kept.score, want->score) << to_string(backend);
    EXPECT_EQ(kept.status, want->status) << to_string(backend);
    EXPECT_EQ(kept.n, want->n) << to_string(backend);
    EXPECT_EQ(kept.mean_intensity.size(), want->mean_intensity.size()) << to_string(backend);
    for (std::size_t c = 0; c < kept.moran.size(); ++c)
      if (!std::isnan(want->moran[c])) ASSERT_EQ(kept.moran[c], want->moran[c]) << c;
    EXPECT_EQ(kept.multiplier, want->multiplier) << to_string(backend);
    // start/collect into a kept result gives the same.
    auto ticket = scorer->start(images.back(), setup.metric);
    ASSERT_TRUE(ticket);
    FrameScore collected;
    ASSERT_TRUE(scorer->collect_into(*ticket, collected));
    EXPECT_EQ(collected.score, want->score) << to_string(backend);
    EXPECT_EQ(collected.n, want->n) << to_string(backend);
  }
  test::expect_no_validation_messages(*log);
}

TEST(FrameReader, SteadyStateCpuScoresOfTallImagesTakeNothingFromTheHeap) {
  // 128-beam images (the OS-x-128's rows and cells) of smooth ranges with holes: every band's
  // GEMM multiplies a 1024 x 1024 matrix, whose packing buffers Eigen's own product would take
  // from the heap (malloc, which operator new does not see) on every frame.
  if (!bench::heap_allocation_count()) GTEST_SKIP() << "a sanitizer build: its runtime owns malloc";
  ImageGeometry g = default_frame_setup().geometry;
  g.rows = 128;
  g.row_elevation_deg.clear();
  std::vector<RangeImage> images;
  for (int f = 0; f < 3; ++f) {
    RangeImage im = RangeImage::empty(g);
    for (int u = 0; u < g.rows; ++u)
      for (int v = 0; v < g.cols; ++v) {
        const std::size_t i = static_cast<std::size_t>(u) * g.cols + v;
        if ((u * 7 + v * 3 + f) % 11 == 0) continue;  // a pixel without a return
        im.range[i] = 5.0f + 0.01f * u + 2.0f * std::sin(0.01f * v + f);
        im.intensity[i] = static_cast<float>((u + v) % 50);
      }
    images.push_back(std::move(im));
  }
  MetricConfig metric = default_frame_setup().metric;
  metric.cell_rows = 16;  // the 128-beam presets' cells: 1024 pixels, GEMMs of 1024 rows
  auto scorer = make_scorer(Backend::cpu);
  ASSERT_TRUE(scorer);
  FrameScore kept;
  for (const RangeImage& im : images) ASSERT_TRUE((*scorer)->score_into(im, metric, kept));
  const uint64_t before = *bench::heap_allocation_count();
  for (const RangeImage& im : images) ASSERT_TRUE((*scorer)->score_into(im, metric, kept));
  EXPECT_EQ(*bench::heap_allocation_count() - before, 0u) << "mallocs in " << images.size() << " frames";
  // The kept result is the score of the last image (the buffers were not merely reused).
  auto want = (*scorer)->score(images.back(), metric);
  ASSERT_TRUE(want);
  EXPECT_EQ(kept.score, want->score);
  EXPECT_EQ(kept.n, want->n);
}

TEST(FrameReader, KeptPointsAreTheFilesAndAllocateNothingOnceWarm) {
  LIDARQ_REQUIRE_DATA();
  const FrameSetup& setup = default_frame_setup();
  const std::vector<std::string> paths = kitti_frames();
  FrameReader reader(setup, 2);
  reader.keep_points(true);
  SetupFrame out;
  for (const std::string& p : paths) {
    ASSERT_TRUE(reader.load(p, out)) << p;
    // The points as read, for the device to project; no image, no checks yet.
    auto read = read_frame(p, setup);
    ASSERT_TRUE(read) << p;
    const auto& cloud = std::get<PointCloud>(*read);
    ASSERT_TRUE(out.cloud) << p;
    EXPECT_EQ(out.cloud->x, cloud.x) << p;
    EXPECT_EQ(out.cloud->intensity, cloud.intensity) << p;
    EXPECT_TRUE(out.image.range.empty()) << p;
    EXPECT_EQ(out.stats.points_in, 0u) << p;
    EXPECT_TRUE(out.warnings.empty()) << p;
  }
  const uint64_t before = allocation_count();
  for (const std::string& p : paths) ASSERT_TRUE(reader.load(p, out)) << p;
  EXPECT_EQ(allocation_count() - before, 0u) << "allocations in " << paths.size() << " frames";
}

TEST(FrameReader, CountsAllocationsAtAll) {
  // The counter itself: an allocation is seen (else the test above proves nothing). The
  // vector escapes through a volatile pointer, so the compiler may not elide its allocation.
  const uint64_t before = allocation_count();
  std::vector<int> v(1000 + before % 2);
  static volatile const int* escape;
  escape = v.data();
  EXPECT_GE(allocation_count() - before, 1u);
  // And malloc, where the build counts it.
  if (const auto heap = bench::heap_allocation_count()) {
    // Called through a volatile pointer: the compiler may drop a malloc it can see freed.
    void* (*volatile allocate)(std::size_t) = std::malloc;
    void* p = allocate(64);
    EXPECT_GE(*bench::heap_allocation_count() - *heap, 1u);
    std::free(p);
  }
}

}  // namespace
}  // namespace lidarq
