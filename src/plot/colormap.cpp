// Colour maps as polynomial fits (viridis after Matt Zucker's, turbo after Google's published
// approximation): a few coefficients instead of 256-entry tables, within a level or two of them.

#include <algorithm>
#include <array>
#include <cmath>

#include "lidarq/plot.hpp"

namespace lidarq::plot {

namespace {

uint8_t to_byte(double v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); }

Rgb viridis(double t) {
  static constexpr std::array<std::array<double, 3>, 7> c = {{
      {0.2777273272234177, 0.005407344544966578, 0.3340998053353061},
      {0.1050930431085774, 1.404613529898575, 1.384590162594685},
      {-0.3308618287255563, 0.214847559468213, 0.09509516302823659},
      {-4.634230498983486, -5.799100973351585, -19.33244095627987},
      {6.228269936347081, 14.17993336680509, 56.69055260068105},
      {4.776384997670288, -13.74514537774601, -65.35303263337234},
      {-5.435455855934631, 4.645852612178535, 26.3124352495832},
  }};
  std::array<double, 3> v{};
  for (int k = 0; k < 3; ++k) {
    double acc = c[6][k];
    for (int i = 5; i >= 0; --i) acc = c[i][k] + t * acc;
    v[k] = acc;
  }
  return {to_byte(v[0]), to_byte(v[1]), to_byte(v[2])};
}

Rgb turbo(double t) {
  const double t2 = t * t, t3 = t2 * t, t4 = t3 * t, t5 = t4 * t;
  const double r = 0.13572138 + 4.61539260 * t - 42.66032258 * t2 + 132.13108234 * t3 -
                   152.94239396 * t4 + 59.28637943 * t5;
  const double g = 0.09140261 + 2.19418839 * t + 4.84296658 * t2 - 14.18503333 * t3 +
                   4.27729857 * t4 + 2.82956604 * t5;
  const double b = 0.10667330 + 12.64194608 * t - 60.58204836 * t2 + 110.36276771 * t3 -
                   89.90310912 * t4 + 27.34824973 * t5;
  return {to_byte(r), to_byte(g), to_byte(b)};
}

}  // namespace

Rgb colormap(Colormap map, double t) {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  return map == Colormap::turbo ? turbo(t) : viridis(t);
}

}  // namespace lidarq::plot
