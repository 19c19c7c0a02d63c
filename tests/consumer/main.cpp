// Scores synthetic range images through the installed library's public headers only, on the
// two host backends, and checks what the metric says about them: a smooth surface is strongly
// autocorrelated (Moran's I near 1), both backends agree, an image with no returns has no
// score. Exit 0 when all hold; a line on stderr for each that does not.

#include <cmath>
#include <cstdio>
#include <string>

#include "lidarq/range_image.hpp"
#include "lidarq/scorer.hpp"

namespace {

int failures = 0;

void check(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "lidarq_consumer: FAILED: %s\n", what.c_str());
    ++failures;
  }
}

// 16 x 128 pixels, 2 x 2 cells of 8 x 64: ranges rise smoothly across each row.
lidarq::RangeImage smooth_image() {
  lidarq::ImageGeometry g;
  g.rows = 16;
  g.cols = 128;
  auto image = lidarq::RangeImage::empty(g);
  for (int u = 0; u < g.rows; ++u)
    for (int v = 0; v < g.cols; ++v) {
      const auto i = static_cast<std::size_t>(u) * g.cols + v;
      image.range[i] = 10.0f + 0.1f * static_cast<float>(v) + 0.05f * static_cast<float>(u);
      image.intensity[i] = 0.5f;
    }
  return image;
}

}  // namespace

int main() {
  lidarq::MetricConfig config;
  config.cell_rows = 8;
  config.cell_cols = 64;
  const auto image = smooth_image();

  double scores[2] = {0, 0};
  const char* backends[2] = {"reference", "cpu"};
  for (int b = 0; b < 2; ++b) {
    auto scorer = lidarq::make_scorer(backends[b]);
    if (!scorer) {
      check(false, std::string(backends[b]) + ": " + scorer.error().message);
      continue;
    }
    auto frame = (*scorer)->score(image, config);
    if (!frame) {
      check(false, std::string(backends[b]) + ": " + frame.error().message);
      continue;
    }
    check(frame->grid.cells() == 4, std::string(backends[b]) + ": 2 x 2 cells");
    check(frame->cells_occupied == 4, std::string(backends[b]) + ": every cell occupied");
    check(frame->score.has_value(), std::string(backends[b]) + ": a score");
    scores[b] = frame->score.value_or(NAN);
    check(scores[b] > 0.5 && scores[b] <= 1.0,
          std::string(backends[b]) + ": smooth surface scores in (0.5, 1], got " +
              std::to_string(scores[b]));

    auto none = (*scorer)->score(lidarq::RangeImage::empty(image.geometry), config);
    check(none && !none->score && none->status == lidarq::FrameStatus::no_returns,
          std::string(backends[b]) + ": no returns, no score");
  }
  check(std::abs(scores[0] - scores[1]) < 1e-4,
        "cpu " + std::to_string(scores[1]) + " agrees with reference " + std::to_string(scores[0]));
  if (failures == 0) std::printf("lidarq_consumer: ok (score %.6f)\n", scores[0]);
  return failures == 0 ? 0 : 1;
}
