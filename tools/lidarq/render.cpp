// `lidarq render`: one frame's range image as a picture — pixels coloured by range or
// intensity, the cell grid drawn, and the cells whose Moran's I is below a threshold outlined
// in red (the paper's figure of grids with and without interference).

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "frame_loader.hpp"
#include "source_frames.hpp"
#include "lidarq/plot.hpp"

namespace lidarq::cli {

namespace {

// The header band above the image: two lines of text at font scale 2. Below the image a
// footer of azimuth ticks and the colour bar; right of it a margin of elevation ticks.
constexpr int kTextScale = 2;
constexpr int kHeader = 52;
constexpr int kFooter = 48;
constexpr int kMargin = 56;
constexpr int kBarWidth = 256;
constexpr plot::Rgb kOutline{255, 0, 0};  // viridis has no red, so this is only ever an outline
constexpr plot::Rgb kGridLine{110, 110, 110};
constexpr plot::Rgb kHeaderBg{24, 24, 24};
constexpr plot::Rgb kHeaderText{235, 235, 235};

struct RenderOptions {
  ScoringOptions scoring;
  std::string out;
  std::string color = "range";
  std::string colormap = "viridis";
  double threshold = 0.2;
  int scale = 4;
  int64_t frame_index = 0;
  SourceCli sources;
  std::string file;
};

// The value at fraction q of the sorted values (nearest rank); 0 for none.
double quantile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Maps a pixel to [0, 1]: log range between the 1st and 99th percentile (near returns, snow
// and spray, stay distinguishable), or intensity up to its 99th percentile (one retroreflector
// must not darken the rest).
struct Shade {
  bool by_range = true;
  double lo = 0, hi = 1;
  double operator()(float range, float intensity) const {
    if (by_range) return std::log(std::max(range, 1e-3f) / lo) / std::log(hi / lo);
    return intensity / hi;
  }
  // The value at bar fraction t, for the colour bar's ends.
  double value_at(double t) const { return by_range ? lo * std::pow(hi / lo, t) : t * hi; }
};

// The per-cell term the score averages (combine(I, K): intensity-weighted when the multiplier
// is on), mapped from [-1, 1] (Moran's I's range) to the colour map.
double term_shade(double term) { return (term + 1.0) / 2.0; }

// Ticks: azimuth every 45 degrees under the image, elevation every 5 degrees right of it.
void draw_ticks(plot::Image& pic, const ImageGeometry& g, int scale) {
  const int y0 = kHeader + g.rows * scale;
  for (int az = 180; az >= -180; az -= 45) {
    if (az > g.az_max_deg || az < g.az_min_deg) continue;
    const int x = static_cast<int>(std::lround((g.az_max_deg - az) / g.delta_az()));
    plot::draw_line(pic, x, y0, x, y0 + 6, kHeaderText);
    const std::string label = fmt::format("{}", az);
    plot::draw_text(pic, std::clamp(x - plot::text_width(label) / 2, 0, pic.width - 1), y0 + 9,
                    label, kHeaderText);
  }
  const int x0 = g.cols;
  int last_y = -1000;  // a label closer than a text line to the one above is left out
  for (int el = 90; el >= -90; el -= 5) {
    int best = -1;
    for (int u = 0; u < g.rows; ++u)
      if (best < 0 || std::abs(g.row_angle(u) - el) < std::abs(g.row_angle(best) - el)) best = u;
    if (el > g.el_max_deg || el < g.el_min_deg || std::abs(g.row_angle(best) - el) > 1.0) continue;
    const int y = kHeader + best * scale + scale / 2;
    if (y - last_y < plot::text_height() + 2) continue;
    last_y = y;
    plot::draw_line(pic, x0, y, x0 + 6, y, kHeaderText);
    plot::draw_text(pic, x0 + 9, y - plot::text_height() / 2, fmt::format("{}", el), kHeaderText);
  }
}

// The colour bar on the footer's second line, at its right: "<what> <low> [bar] <high>".
void draw_colour_bar(plot::Image& pic, plot::Colormap map, int y, const std::string& what,
                     const std::string& low, const std::string& high) {
  const int x = std::max(0, pic.width - kMargin - kBarWidth - plot::text_width(high) - 12);
  for (int i = 0; i < kBarWidth; ++i)
    plot::fill_rect(pic, x + i, y, 1, plot::text_height(), plot::colormap(map, i / double(kBarWidth - 1)));
  plot::draw_text(pic, x + kBarWidth + 6, y, high, kHeaderText);
  const std::string left = what + "  " + low;
  plot::draw_text(pic, std::max(0, x - plot::text_width(left) - 6), y, left, kHeaderText);
}

Shade make_shade(const RangeImage& im, bool by_range) {
  std::vector<float> v;
  for (std::size_t i = 0; i < im.range.size(); ++i)
    if (im.range[i] > 0) v.push_back(by_range ? im.range[i] : im.intensity[i]);
  Shade s;
  s.by_range = by_range;
  if (by_range) {
    s.lo = std::max(quantile(v, 0.01), 1e-3);
    s.hi = std::max(quantile(v, 0.99), s.lo * 1.01);
  } else {
    s.hi = quantile(v, 0.99);
    if (!(s.hi > 0)) s.hi = 1;
  }
  return s;
}

int run_render(RenderOptions& o) {
  auto setup = resolve_scoring_options(o.scoring, {o.file}, GridCheck::per_frame);
  if (!setup) return usage_error(setup.error().message);
  if (o.scale < 1 || o.scale > 64) return usage_error("--scale must be 1..64");
  if (!std::isfinite(o.threshold)) return usage_error("--threshold must be a number");
  auto sources = source_options(o.sources, o.scoring);
  if (!sources) return usage_error(sources.error().message);
  if (o.frame_index > 0 && !is_container_file(o.file))
    return usage_error("--frame: " + o.file + " holds one frame (frame 0)");
  return run_with_scorer(o.scoring.backend, [&](Scorer& scorer) {
    // Frame K of a capture or bag; a plain file's only frame.
    Result<SetupFrame> frame = Error{};
    for_each_frame(o.file, *setup, *sources, o.frame_index, [&](InputFrame& f) {
      frame = std::move(f.image);
      return false;
    });
    if (!frame) return failed(frame.error().message);
    auto scored = scorer.score(frame->image, setup->metric);
    if (!scored) return failed(scored.error().with_context(o.file).message);
    const RangeImage& im = frame->image;
    const GridShape& g = scored->grid;
    const int s = o.scale;
    plot::Image pic =
        plot::Image::filled(im.cols() + kMargin, kHeader + im.rows() * s + kFooter, {0, 0, 0});
    const Shade shade = make_shade(im, o.color == "range");
    const auto map = o.colormap == "turbo" ? plot::Colormap::turbo : plot::Colormap::viridis;
    const MetricConfig& config = setup->metric;
    auto term = [&](int r, int c) {
      const auto i = static_cast<std::size_t>(r * g.cols + c);
      return combine(scored->moran[i], scored->multiplier[i], config.intensity);
    };
    for (int u = 0; u < im.rows(); ++u)
      for (int v = 0; v < im.cols(); ++v)
        if (im.range_at(u, v) > 0) {
          const double t = o.color == "term" ? term_shade(term(u / g.cell_rows, v / g.cell_cols))
                                             : shade(im.range_at(u, v), im.intensity_at(u, v));
          plot::fill_rect(pic, v, kHeader + u * s, 1, s, plot::colormap(map, t));
        }
    const int cell_h = g.cell_rows * s;
    const int image_bottom = kHeader + im.rows() * s;
    for (int r = 1; r < g.rows; ++r)
      plot::draw_line(pic, 0, kHeader + r * cell_h, im.cols() - 1, kHeader + r * cell_h, kGridLine);
    for (int c = 1; c < g.cols; ++c)
      plot::draw_line(pic, c * g.cell_cols, kHeader, c * g.cell_cols, image_bottom - 1, kGridLine);
    int outlined = 0;
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) {
        const double value = term(r, c);
        if (std::isnan(value) || !(value < o.threshold)) continue;  // empty cells: not judged
        ++outlined;
        plot::draw_rect(pic, c * g.cell_cols, kHeader + r * cell_h, g.cell_cols, cell_h, kOutline, 2);
      }
    plot::fill_rect(pic, 0, image_bottom, pic.width, kFooter, kHeaderBg);
    plot::fill_rect(pic, im.cols(), kHeader, kMargin, im.rows() * s, kHeaderBg);
    draw_ticks(pic, im.geometry, s);
    const int bar_y = image_bottom + 26;
    if (o.color == "term")
      draw_colour_bar(pic, map, bar_y, config.gamma_ref ? "cell term (I, K-weighted)" : "cell term (I)",
                      "-1", "1");
    else
      draw_colour_bar(pic, map, bar_y, o.color == "range" ? "range, m (log)" : "intensity",
                      fmt::format("{:.3g}", shade.value_at(0)), fmt::format("{:.3g}", shade.value_at(1)));
    const std::string score = scored->score ? fmt::format("{:.4f}", *scored->score)
                                            : std::string("null (") + to_string(scored->status) + ")";
    plot::fill_rect(pic, 0, 0, pic.width, kHeader, kHeaderBg);
    plot::draw_text(pic, 6, 6, fmt::format("{}{}   score {}   {} {}", std::filesystem::path(o.file).filename().string(),
                                            is_container_file(o.file) ? fmt::format(" #{}", o.frame_index) : "",
                                            score, o.color, o.colormap), kHeaderText, kTextScale);
    plot::draw_text(pic, 6, 6 + 22,
                    fmt::format("term < {:g} outlined: {} of {} occupied cells ({}x{} grid of {}x{})",
                                o.threshold, outlined, scored->cells_occupied, g.rows, g.cols,
                                g.cell_rows, g.cell_cols),
                    kHeaderText, kTextScale);
    if (auto ok = plot::write_png(o.out, pic); !ok) return failed(ok.error().message);
    fmt::print("wrote {} ({}x{}): score {}, {} of {} occupied cells with term < {:g} outlined\n", o.out,
               pic.width, pic.height, score, outlined, scored->cells_occupied, o.threshold);
    return static_cast<int>(kExitOk);
  });
}

}  // namespace

Command add_render_command(CLI::App& parent) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* app = parent.add_subcommand(
      "render", "Draw a frame's range image with its cell grid, low-I cells outlined in red");
  add_scoring_options(*app, o->scoring);
  app->add_option("--out", o->out, "The PNG to write")->required()->group("Output");
  app->add_option("--color", o->color,
                  "Colour pixels by range (log scale), intensity, or term: each cell's term in the "
                  "score, combine(I, K) (I when the multiplier is off), as a heatmap")
      ->check(CLI::IsMember({"range", "intensity", "term"}))
      ->group("Output");
  app->add_option("--colormap", o->colormap, "viridis (default) or turbo")
      ->check(CLI::IsMember({"viridis", "turbo"}))
      ->group("Output");
  app->add_option("--threshold", o->threshold,
                  "Outline the occupied cells whose term (combine(I, K); I without --gamma-ref) "
                  "is below this (default 0.2)")
      ->group("Output");
  app->add_option("--scale", o->scale, "Pixels per image row (default 4)")->group("Output");
  app->add_option("--frame", o->frame_index,
                  "Which frame of a capture or bag to draw (0-based; default 0)")
      ->check(CLI::NonNegativeNumber)
      ->group("Input");
  add_source_options(*app, o->sources);
  app->add_option("FRAME", o->file, "The frame to draw (a frame file, or a capture with --frame)")
      ->required();
  app->footer(fmt::format(
      "The picture is COLS + {} pixels wide and {} + ROWS*SCALE + {} tall: a {}-pixel header "
      "(file, score, counts), then one pixel per column and SCALE per row, elevation ticks "
      "in the {}-pixel margin at the right, azimuth ticks and the colour bar in the {}-pixel "
      "footer. No-return pixels are black, cell borders grey, outlined cells red (2 px inside "
      "the cell).",
      kMargin, kHeader, kFooter, kHeader, kMargin, kFooter));
  return {app, [o] { return run_render(*o); }};
}

}  // namespace lidarq::cli
