// The picture library: PNGs that libpng reads back with the curve where it must be, SVGs that
// hold the series and labels, errors that name the path, and degenerate data drawn without a
// crash.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "lidarq/plot.hpp"
#include "plot/axes.hpp"
#include "support/test_env.hpp"

namespace lidarq::plot {
namespace {

namespace fs = std::filesystem;

std::string scratch(const std::string& name) { return (fs::path(test::temp_dir()) / name).string(); }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool same(Rgb a, Rgb b) { return a.r == b.r && a.g == b.g && a.b == b.b; }

// Whether any pixel within `radius` of (x, y) has colour c.
bool colour_near(const Image& im, int x, int y, Rgb c, int radius = 2) {
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx)
      if (same(im.at(x + dx, y + dy), c)) return true;
  return false;
}

int count_colour(const Image& im, Rgb c) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) n += same(im.at(x, y), c);
  return n;
}

constexpr Rgb kRed{200, 0, 0}, kGreen{0, 160, 0}, kThreshold{10, 20, 230};

LinePlot two_lines() {
  LinePlot p;
  p.title = "Frame score";
  p.x_label = "frame";
  p.y_label = "score";
  Series rising{"rising", {0, 1, 2, 3, 4}, {0, 1, 2, 3, 4}, kRed};
  Series flat{"flat", {0, 4}, {1, 1}, kGreen};
  p.series = {rising, flat};
  p.hlines = {{2.5, "threshold 2.5", kThreshold}};
  return p;
}

TEST(Plot, PngIsReadableAndTheCurvesAreWhereTheyMustBe) {
  const LinePlot p = two_lines();
  const std::string path = scratch("lines.png");
  ASSERT_TRUE(write_plot(path, p).ok());
  const std::string bytes = slurp(path);
  ASSERT_GE(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  auto im = read_png(path);
  ASSERT_TRUE(im.ok()) << im.error().message;
  EXPECT_EQ(im->width, p.width);
  EXPECT_EQ(im->height, p.height);
  // The pixel of each data point, from the same layout the renderer used.
  const detail::Layout l = detail::make_layout(p);
  for (double v : {0.5, 1.5, 2.5, 3.5}) {
    const auto px = l.to_pixel(v, v);
    EXPECT_TRUE(colour_near(*im, static_cast<int>(std::lround(px.x)), static_cast<int>(std::lround(px.y)), kRed))
        << "rising line missing at x=" << v;
    const auto flat = l.to_pixel(v, 1);
    EXPECT_TRUE(colour_near(*im, static_cast<int>(std::lround(flat.x)), static_cast<int>(std::lround(flat.y)), kGreen))
        << "flat line missing at x=" << v;
  }
  // Dashed threshold line and its label, in the threshold's colour.
  EXPECT_GT(count_colour(*im, kThreshold), 100);
  // No red far from the rising line: e.g. the top-left corner of the plot area.
  EXPECT_FALSE(colour_near(*im, l.left + 20, l.top + 20, kRed, 5));
  // Text is drawn: dark pixels in the title band.
  int dark = 0;
  for (int y = 0; y < l.top; ++y)
    for (int x = 0; x < im->width; ++x) dark += im->at(x, y).r < 100;
  EXPECT_GT(dark, 50);
}

TEST(Plot, TicksAreNiceAndCoverTheData) {
  auto a = detail::make_axis({0.13, 0.87}, std::nullopt, std::nullopt, false, true, 6);
  EXPECT_LE(a.lo, 0.13);
  EXPECT_GE(a.hi, 0.87);
  ASSERT_GE(a.ticks.size(), 4u);
  const double step = a.ticks[1] - a.ticks[0];
  EXPECT_NEAR(step, 0.1, 1e-12);  // 0.74 / 5 = 0.148 rounds to the nice step 0.1
  EXPECT_EQ(a.labels[1], "0.2");
  EXPECT_EQ(a.labels.front(), "0.1");
  EXPECT_EQ(a.labels.back(), "0.9");
  auto lg = detail::make_axis({3, 4000}, std::nullopt, std::nullopt, true, true, 6);
  EXPECT_DOUBLE_EQ(lg.lo, 1);
  EXPECT_DOUBLE_EQ(lg.hi, 10000);
  EXPECT_EQ(lg.labels.front(), "1");
  EXPECT_EQ(lg.labels.back(), "10000");
  EXPECT_EQ(lg.ticks.size(), 5u);
}

TEST(Plot, LogAxesSkipValuesTheyCannotShow) {
  LinePlot p;
  p.log_x = p.log_y = true;
  p.series = {{"cost", {1, 10, 100, 0, 1000}, {1e-3, 1e-2, -1, 1e-1, 1}, kRed}};
  const detail::Layout l = detail::make_layout(p);
  EXPECT_DOUBLE_EQ(l.y.lo, 1e-3);
  EXPECT_DOUBLE_EQ(l.y.hi, 1);
  // Points 3 (y < 0) and 4 (x = 0) break the curve: only the first segment is drawable.
  EXPECT_EQ(detail::polylines(p.series[0], l).size(), 1u);
  EXPECT_TRUE(write_plot(scratch("log.png"), p).ok());
  EXPECT_TRUE(write_plot(scratch("log.svg"), p).ok());
}

TEST(Plot, SvgHoldsTheSeriesAndLabels) {
  const std::string path = scratch("lines.svg");
  ASSERT_TRUE(write_plot(path, two_lines()).ok());
  const std::string svg = slurp(path);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find(R"(<polyline class="series" data-label="rising")"), std::string::npos);
  EXPECT_NE(svg.find(R"(data-label="flat")"), std::string::npos);
  EXPECT_NE(svg.find("stroke=\"#c80000\""), std::string::npos);
  for (const char* label : {">Frame score<", ">frame<", ">score<", ">threshold 2.5<", ">rising<", ">flat<"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  EXPECT_NE(svg.find("class=\"hline\""), std::string::npos);
}

TEST(Plot, SvgEscapesText) {
  LinePlot p;
  p.title = "a < b & \"c\"";
  p.series = {{"x<y", {0, 1}, {0, 1}}};
  const std::string svg = render_svg(p);
  EXPECT_NE(svg.find("a &lt; b &amp; &quot;c&quot;"), std::string::npos);
  EXPECT_EQ(svg.find("x<y"), std::string::npos);
}

TEST(Plot, BadPathsAreErrorsNamingThePath) {
  const std::string missing = scratch("no-such-dir/plot.png");
  auto png = write_plot(missing, two_lines());
  ASSERT_FALSE(png.ok());
  EXPECT_EQ(png.error().code, Errc::io);
  EXPECT_NE(png.error().message.find(missing), std::string::npos) << png.error().message;
  const std::string svg_path = scratch("no-such-dir/plot.svg");
  auto svg = write_plot(svg_path, two_lines());
  ASSERT_FALSE(svg.ok());
  EXPECT_NE(svg.error().message.find(svg_path), std::string::npos);
  auto ext = write_plot(scratch("plot.gif"), two_lines());
  ASSERT_FALSE(ext.ok());
  EXPECT_EQ(ext.error().code, Errc::invalid_argument);
  EXPECT_NE(ext.error().message.find("plot.gif"), std::string::npos);
  auto not_png = read_png(scratch("lines.svg"));
  EXPECT_FALSE(not_png.ok());
  EXPECT_FALSE(read_png(missing).ok());
}

TEST(Plot, DegenerateDataDrawsWithoutCrashing) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<LinePlot> cases(7);
  cases[0].title = "no series";
  cases[1].series = {{"empty", {}, {}}};
  cases[2].series = {{"one point", {3}, {7}, kRed}};
  cases[3].series = {{"constant", {0, 1, 2}, {5, 5, 5}, kRed}};
  cases[4].series = {{"nan", {0, 1, 2, 3, 4}, {1, nan, 2, inf, 3}, kRed}};
  cases[5].series = {{"all nan", {nan, nan}, {nan, nan}}};
  cases[6].series = {{"mismatched", {0, 1, 2}, {1}}};
  cases[6].width = 10;  // below the minimum: clamped
  cases[6].height = -5;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(i);
    const std::string png = scratch("degenerate" + std::to_string(i) + ".png");
    ASSERT_TRUE(write_plot(png, cases[i]).ok());
    EXPECT_TRUE(read_png(png).ok());
    ASSERT_TRUE(write_plot(scratch("degenerate" + std::to_string(i) + ".svg"), cases[i]).ok());
  }
  // A lone point is still visible (as a marker), and the constant line is centred.
  const Image one = render_plot(cases[2]);
  EXPECT_GT(count_colour(one, kRed), 10);
  const detail::Layout l = detail::make_layout(cases[3]);
  EXPECT_LT(l.y.lo, 5);
  EXPECT_GT(l.y.hi, 5);
  EXPECT_GT(count_colour(render_plot(cases[3]), kRed), 100);
  // NaN splits the curve instead of drawing through it.
  const detail::Layout ln = detail::make_layout(cases[4]);
  EXPECT_TRUE(detail::polylines(cases[4].series[0], ln).empty());
  EXPECT_EQ(detail::marker_points(cases[4].series[0], ln).size(), 3u);
}

TEST(Plot, FarOffPointsAreClippedToThePlotArea) {
  LinePlot p;
  p.y_min = 0;
  p.y_max = 1;
  p.series = {{"spike", {0, 1, 2}, {0.5, 1e300, 0.5}, kRed}};
  const Image im = render_plot(p);
  const detail::Layout l = detail::make_layout(p);
  for (int y = 0; y < l.top - 1; ++y)
    for (int x = 0; x < im.width; ++x) ASSERT_FALSE(same(im.at(x, y), kRed)) << x << "," << y;
  EXPECT_GT(count_colour(im, kRed), 50);
}

TEST(Image, TextAndShapesStayInsideTheImage) {
  Image im = Image::filled(20, 10, {255, 255, 255});
  draw_text(im, -5, -3, "Hello, world", {0, 0, 0}, 2);
  draw_text_up(im, 15, -40, "vertical", {0, 0, 0});
  draw_line(im, -100, -100, 1000, 1000, {0, 0, 0}, 3);
  draw_rect(im, -1, -1, 30, 30, {0, 0, 0}, 2);
  EXPECT_EQ(im.rgb.size(), 20u * 10 * 3);
  EXPECT_EQ(text_width("ab", 1), 11);
  EXPECT_EQ(text_height(2), 14);
  EXPECT_TRUE(same(im.at(-1, 0), Rgb{}));
}

TEST(Image, ColormapsRunFromDarkToLight) {
  const Rgb lo = colormap(Colormap::viridis, 0), hi = colormap(Colormap::viridis, 1);
  EXPECT_NEAR(lo.r, 68, 4);
  EXPECT_NEAR(lo.b, 84, 4);
  EXPECT_NEAR(hi.r, 253, 4);
  EXPECT_NEAR(hi.g, 231, 4);
  const auto lum = [](Rgb c) { return 0.3 * c.r + 0.59 * c.g + 0.11 * c.b; };
  for (double t = 0.1; t <= 1.0; t += 0.1)
    EXPECT_GT(lum(colormap(Colormap::viridis, t)), lum(colormap(Colormap::viridis, t - 0.1)));
  EXPECT_TRUE(same(colormap(Colormap::viridis, std::nan("")), lo));
  EXPECT_TRUE(same(colormap(Colormap::turbo, -3), colormap(Colormap::turbo, 0)));
}

}  // namespace
}  // namespace lidarq::plot
