// The sensor presets. Angles are the manufacturers' nominal values unless a comment says
// otherwise; a particular unit's calibration differs by a few hundredths of a degree, which the
// nearest-beam row assignment absorbs.
//
// Column counts: for spinning sensors the largest multiple of 64 that does not exceed the
// firings per revolution at 10 Hz, so every column of every row gets a return (more columns
// than firings would leave periodic empty pixels: the same artefact in azimuth that uniform
// binning makes in elevation). Ouster sensors scan at a fixed 512, 1024 or 2048.

#include "lidarq/sensors.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <span>
#include <string_view>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace lidarq {
namespace {

// Velodyne HDL-64E of the KITTI recordings, highest first. Not the datasheet's angles: the
// HDL-64E's lasers sit at different heights, so a point's elevation seen from the sensor origin
// is its beam's angle plus an offset that shrinks with range (about +0.5 degrees at 10-20 m). These
// are the median elevations of the 64 scan rings of kitti_hdl64/000004.bin (points beyond 8 m;
// rings found by scan unfolding), rounded to 0.01 degrees: the angles KITTI's points actually
// have. The nominal ones are +2..-8.33 (upper block, ~1/3 degree) and -8.83..-24.33 (lower,
// 1/2 degree); the measured blocks keep those spacings (0.34 and 0.49 degrees), shifted up.
constexpr std::array<double, 64> kKittiHdl64 = {
    2.62,   2.25,   2.03,   1.58,   1.28,   0.87,   0.60,   0.21,   -0.12,  -0.54,  -0.84,
    -1.17,  -1.55,  -1.86,  -2.16,  -2.52,  -2.83,  -3.24,  -3.53,  -3.91,  -4.25,  -4.60,
    -4.91,  -5.28,  -5.65,  -5.97,  -6.27,  -6.53,  -6.89,  -7.23,  -7.46,  -7.83,  -8.43,
    -8.96,  -9.43,  -9.82,  -10.28, -10.88, -11.37, -11.78, -12.19, -12.63, -13.11, -13.66,
    -14.24, -14.67, -15.17, -15.53, -16.16, -16.68, -17.25, -17.71, -18.20, -18.62, -19.06,
    -19.62, -20.11, -20.78, -21.23, -21.66, -22.10, -22.74, -23.21, -23.73};

// The 64-beam sensor of the WADS dataset: wads_snow_sample/elevations_deg.txt, highest first.
// It is the Hesai Pandar64 table below shifted by -0.04 degrees (one entry, -10.085, by -0.2).
constexpr std::array<double, 64> kWads = {
    14.842, 10.992, 8.019,  5.017,  3.000,  1.988,   1.820,   1.648,   1.482,   1.311,   1.144,
    0.973,  0.806,  0.635,  0.468,  0.297,  0.129,   -0.040,  -0.209,  -0.377,  -0.548,  -0.715,
    -0.885, -1.053, -1.224, -1.391, -1.562, -1.728,  -1.900,  -2.068,  -2.238,  -2.405,  -2.576,
    -2.740, -2.913, -3.080, -3.250, -3.415, -3.588,  -3.752,  -3.924,  -4.090,  -4.261,  -4.425,
    -4.598, -4.760, -4.932, -5.097, -5.269, -5.431,  -5.605,  -5.766,  -5.938,  -6.101,  -7.103,
    -8.099, -9.100, -10.085, -11.072, -12.046, -13.014, -13.970, -18.929, -24.937};

// Hesai Pandar64, channels 1-64 (highest first): the default angle correction of Hesai's SDK.
constexpr std::array<double, 64> kPandar64 = {
    14.882, 11.032, 8.059,  5.057,  3.040,  2.028,  1.860,  1.688,  1.522,   1.351,   1.184,
    1.013,  0.846,  0.675,  0.508,  0.337,  0.169,  0.000,  -0.169, -0.337,  -0.508,  -0.675,
    -0.845, -1.013, -1.184, -1.351, -1.522, -1.688, -1.860, -2.028, -2.198,  -2.365,  -2.536,
    -2.700, -2.873, -3.040, -3.210, -3.375, -3.548, -3.712, -3.884, -4.050,  -4.221,  -4.385,
    -4.558, -4.720, -4.892, -5.057, -5.229, -5.391, -5.565, -5.726, -5.898,  -6.061,  -7.063,
    -8.059, -9.060, -9.885, -11.032, -12.006, -12.974, -13.930, -18.889, -24.897};

// Hesai Pandar128 (E3X), channels 1-128 (highest first): the default angle correction of
// Hesai's SDK. Dense (0.125 degrees) from +2 to -6, 0.5 degrees outside.
constexpr std::array<double, 128> kPandar128 = {
    14.436,  13.535,  13.080,  12.624,  12.163,  11.702,  11.237,  10.771,  10.301,  9.830,
    9.355,   8.880,   8.401,   7.921,   7.437,   6.954,   6.467,   5.980,   5.487,   4.997,
    4.501,   4.009,   3.509,   3.014,   2.512,   2.014,   1.885,   1.761,   1.637,   1.511,
    1.386,   1.258,   1.130,   1.009,   0.880,   0.756,   0.630,   0.505,   0.379,   0.251,
    0.124,   0.000,   -0.129,  -0.254,  -0.380,  -0.506,  -0.632,  -0.760,  -0.887,  -1.012,
    -1.141,  -1.266,  -1.393,  -1.519,  -1.646,  -1.773,  -1.901,  -2.027,  -2.155,  -2.282,
    -2.409,  -2.535,  -2.662,  -2.789,  -2.916,  -3.044,  -3.172,  -3.299,  -3.425,  -3.552,
    -3.680,  -3.806,  -3.933,  -4.062,  -4.190,  -4.318,  -4.444,  -4.571,  -4.698,  -4.824,
    -4.951,  -5.081,  -5.209,  -5.336,  -5.463,  -5.589,  -5.717,  -5.843,  -5.968,  -6.099,
    -6.607,  -7.118,  -7.624,  -8.135,  -8.640,  -9.149,  -9.652,  -10.160, -10.664, -11.170,
    -11.670, -12.174, -12.672, -13.173, -13.668, -14.166, -14.658, -15.154, -15.643, -16.135,
    -16.620, -17.108, -17.590, -18.073, -18.548, -19.031, -19.501, -19.981, -20.445, -20.920,
    -21.379, -21.850, -22.304, -22.770, -23.219, -23.680, -24.123, -25.016};

// Velodyne VLP-32C user manual, the laser table's vertical angles, highest first: dense (1/3
// degree) from -3 to +1.67 around the horizon, 40 degrees in all.
constexpr std::array<double, 32> kVlp32c = {
    15.0,   10.333, 7.0,    4.667,  3.333,  2.333,  1.667,  1.333,  1.0,    0.667,  0.333,
    0.0,    -0.333, -0.667, -1.0,   -1.333, -1.667, -2.0,   -2.333, -2.667, -3.0,   -3.333,
    -3.667, -4.0,   -4.667, -5.333, -6.148, -7.254, -8.843, -11.31, -15.639, -25.0};

// `beams` evenly spaced beams from `top` down to `bottom` degrees: each beam on a row centre.
ImageGeometry uniform(int beams, double top, double bottom, int cols) {
  ImageGeometry g;
  g.rows = beams;
  g.cols = cols;
  const double half = (top - bottom) / (beams - 1) / 2;
  g.el_max_deg = top + half;
  g.el_min_deg = bottom - half;
  return g;
}

// A beam table (highest first); the field of view extends half the outer spacing past the
// outer beams, so the outer rows catch as much as the inner ones.
ImageGeometry from_table(std::span<const double> table, int cols) {
  ImageGeometry g;
  g.rows = static_cast<int>(table.size());
  g.cols = cols;
  g.row_elevation_deg.assign(table.begin(), table.end());
  const std::size_t n = table.size();
  g.el_max_deg = table[0] + (table[0] - table[1]) / 2;
  g.el_min_deg = table[n - 1] - (table[n - 2] - table[n - 1]) / 2;
  return g;
}

// The default cell: 64 columns, and rows so that a cell spans a few beams (4 of 16 or 32, 8 of
// 64, 16 of 128).
int default_cell_rows(int rows) { return rows <= 32 ? 4 : rows / 8; }

SensorPreset make(std::string name, std::string description, ImageGeometry g,
                  double intensity_max, RingMapping rings, std::vector<int> allowed_cols = {}) {
  SensorPreset p;
  p.name = std::move(name);
  p.description = std::move(description);
  p.cell_rows = default_cell_rows(g.rows);
  p.cell_cols = 64;
  p.geometry = std::move(g);
  p.intensity_max = intensity_max;
  p.rings = std::move(rings);
  p.allowed_cols = std::move(allowed_cols);
  return p;
}

// Ouster OSx-<beams>: uniform beams over the model's vertical field of view; the `ring` of
// ouster-ros is the channel, 0 the highest. Intensity: the 8-bit calibrated reflectivity.
SensorPreset ouster(const char* model, double half_fov, int beams) {
  return make(fmt::format("{}-{}", model, beams),
              fmt::format("Ouster {}-{}: {} uniform beams over +{}..-{} deg, 512/1024/2048 "
                          "columns",
                          model, beams, beams, half_fov, half_fov),
              uniform(beams, half_fov, -half_fov, 1024), 255.0, RingMapping::top_down(beams),
              {512, 1024, 2048});
}

std::vector<SensorPreset> all_presets() {
  std::vector<SensorPreset> out;
  // Velodyne's ROS driver numbers `ring` by elevation, 0 the lowest beam, for every model.
  out.push_back(make("vlp16", "Velodyne VLP-16: 16 beams every 2 deg from -15 to +15",
                     uniform(16, 15.0, -15.0, 1792), 255.0, RingMapping::bottom_up(16)));
  out.push_back(make("hdl32",
                     "Velodyne HDL-32E: 32 beams every 4/3 deg from -30.67 to +10.67 (nuScenes, "
                     "RADIATE)",
                     uniform(32, 32.0 / 3.0, -92.0 / 3.0, 1024), 255.0,
                     RingMapping::bottom_up(32)));
  // docs/EVALUATION.md section 6: 4 x 128 cells separate clean from noisy HDL-32E frames
  // better than 4 x 64 (mean AUROC over the noise models 0.953 against 0.935).
  out.back().cell_cols = 128;
  {
    ImageGeometry g = from_table(kKittiHdl64, 2048);
    // The near-range spread of KITTI's elevations (see kKittiHdl64) reaches past half a beam
    // spacing; KITTI's own field of view, -25..+3, keeps those points.
    g.el_max_deg = 3.0;
    g.el_min_deg = -25.0;
    out.push_back(make("hdl64",
                       "Velodyne HDL-64E as recorded in KITTI: 64 beams, elevations measured from "
                       "KITTI frames (-23.73..+2.62 deg), reflectance 0..1",
                       std::move(g), 1.0, RingMapping::bottom_up(64)));
    // docs/EVALUATION.md section 6: 4 x 64 cells (4 beams) beat 8 x 64 on HDL-64E frames
    // (mean AUROC over the noise models 0.984 against 0.952).
    out.back().cell_rows = 4;
  }
  // 1800 firings per rotation at 10 Hz (0.2 degrees).
  out.push_back(make("vlp32c",
                     "Velodyne VLP-32C: 32 beams from -25 to +15 deg, dense (1/3 deg) from -3 to "
                     "+1.67",
                     from_table(kVlp32c, 1792), 255.0, RingMapping::bottom_up(32)));
  // WADS frames carry no ring, and the sensor's ring convention is not documented.
  out.push_back(make("wads",
                     "the 64-beam sensor of WADS: its table of beam elevations (-24.94..+14.84 "
                     "deg, dense from -6 to +2)",
                     from_table(kWads, 1792), 255.0, RingMapping{}));
  for (int beams : {32, 64, 128}) out.push_back(ouster("os0", 45.0, beams));
  for (int beams : {32, 64, 128}) out.push_back(ouster("os1", 22.5, beams));
  for (int beams : {32, 64, 128}) out.push_back(ouster("os2", 11.25, beams));
  // Hesai's drivers number `ring` by channel, channel 1 (ring 0) the highest beam.
  out.push_back(make("pandar64",
                     "Hesai Pandar64: 64 beams from -24.9 to +14.9 deg, dense (1/6 deg) from -6 "
                     "to +2",
                     from_table(kPandar64, 1792), 255.0, RingMapping::top_down(64)));
  out.push_back(make("pandar128",
                     "Hesai Pandar128: 128 beams from -25.0 to +14.4 deg, dense (1/8 deg) from -6 "
                     "to +2",
                     from_table(kPandar128, 1792), 255.0, RingMapping::top_down(128)));
  {
    // The paper's LiDAR 2 (1550 nm, 120 x 25 deg, forward-looking). Its scan pattern is not
    // published; 128 x 1280 is about its resolution (0.2 x 0.09 deg). No rings.
    ImageGeometry g;
    g.rows = 128;
    g.cols = 1280;
    g.el_max_deg = 12.5;
    g.el_min_deg = -12.5;
    g.az_min_deg = -60.0;
    g.az_max_deg = 60.0;
    out.push_back(make("forward-120x25",
                       "a forward-looking 120 x 25 deg solid-state unit (the paper's 1550 nm "
                       "LiDAR 2): 128 uniform rows, 1280 columns",
                       std::move(g), 255.0, RingMapping{}));
  }
  return out;
}

const std::vector<SensorPreset>& presets() {
  static const std::vector<SensorPreset> all = all_presets();
  return all;
}

}  // namespace

std::vector<std::string> sensor_names() {
  std::vector<std::string> names;
  for (const auto& p : presets()) names.push_back(p.name);
  return names;
}

Result<SensorPreset> sensor_preset(const std::string& name, int cols) {
  const auto& all = presets();
  auto it = std::find_if(all.begin(), all.end(), [&](const SensorPreset& p) { return p.name == name; });
  if (it == all.end())
    return fail(Errc::invalid_argument,
                fmt::format("unknown sensor '{}' (known: {})", name, fmt::join(sensor_names(), ", ")));
  SensorPreset p = *it;
  if (cols < 0)
    return fail(Errc::invalid_argument, fmt::format("{}: column count {} is negative", name, cols));
  if (cols > 0) {
    if (!p.allowed_cols.empty() &&
        std::find(p.allowed_cols.begin(), p.allowed_cols.end(), cols) == p.allowed_cols.end())
      return fail(Errc::invalid_argument,
                  fmt::format("{}: the sensor scans {} columns, not {}", name,
                              fmt::join(p.allowed_cols, ", "), cols));
    p.geometry.cols = cols;
  }
  if (auto ok = validate(p.geometry); !ok) return ok.error().with_context(name);
  return p;
}

std::string preset_for_model(const std::string& vendor, const std::string& model) {
  std::string name;
  if (vendor == "velodyne") {
    static const std::pair<const char*, const char*> kVelodyne[] = {
        {"HDL-32E", "hdl32"}, {"HDL-64E", "hdl64"}, {"VLP-16", "vlp16"}, {"VLP-32C", "vlp32c"}};
    for (const auto& [m, preset] : kVelodyne)
      if (model == m) name = preset;
  } else if (vendor == "ouster") {
    // "OS-1-128", also with a suffix ("OS-0-128-U1"): the family digit and the beams.
    const std::string_view m = model;
    int beams = 0;
    if (m.size() > 5 && m.substr(0, 3) == "OS-" && m[3] >= '0' && m[3] <= '2' && m[4] == '-') {
      const char* end = m.data() + m.size();
      auto [at, ec] = std::from_chars(m.data() + 5, end, beams);
      if (ec == std::errc() && (at == end || *at == '-'))
        name = fmt::format("os{}-{}", m[3], beams);
    }
  }
  if (name.empty()) return {};
  const auto& all = presets();
  const bool known = std::any_of(all.begin(), all.end(), [&](const SensorPreset& p) { return p.name == name; });
  return known ? name : std::string();
}

}  // namespace lidarq
