#pragma once
// Synthetic evidence: a ray-cast road scene seen by any ImageGeometry, and noise models (rain at
// 905 and 1550 nm, fog, snow, dust, interference, a failing unit) applied to any cloud, each
// point labelled with what the model did to it. docs/SIMULATION.md gives every model's form,
// its parameters and where it comes from.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/geometry.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

// ---------------------------------------------------------------------------------------------
// The scene. World frame: x along the road, y to the left, z up, ground at z = 0; the sensor
// sits at (0, 0, sensor height). Clouds come out in the sensor frame (ground at z = -height).

/// An axis-aligned box (buildings, vehicles), metres in the world frame.
struct SceneBox {
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0, z0 = 0, z1 = 0;
  double reflectivity = 0.5;  // in [0, 1]
};

/// A vertical cylinder standing on the ground (poles, posts, trunks).
struct ScenePole {
  double x = 0, y = 0, radius = 0.15, height = 6.0;
  double reflectivity = 0.4;
};

/// A sphere (a clump of leaves: many small ones make vegetation's partial returns).
struct SceneSphere {
  double x = 0, y = 0, z = 0, radius = 0.1;
  double reflectivity = 0.35;
};

/// Vegetation: leaves inside a crown, tested only for rays that enter the crown's sphere.
struct SceneTree {
  SceneSphere crown;  // the bounding sphere (never hit itself)
  std::vector<SceneSphere> leaves;
};

/// Everything a beam can hit besides the ground plane.
struct Scene {
  double ground_reflectivity = 0.25;
  bool has_ground = true;
  std::vector<SceneBox> boxes;
  std::vector<ScenePole> poles;
  std::vector<SceneTree> trees;
};

/// The layout make_scene draws: a straight road along x with buildings on both sides,
/// vehicles in the lanes, poles along the kerbs and a few trees.
struct SceneParams {
  double road_half_width_m = 7.0;  // kerb at |y| = 7: two lanes each way of 3.5 m
  double setback_m = 12.0;         // building facades at |y| >= setback
  double extent_m = 130.0;         // buildings and vehicles within |x| <= extent
  int vehicles = 10;               // placed in the lanes, never on the sensor
  double pole_spacing_m = 25.0;    // along both kerbs; <= 0: no poles
  int trees = 6;
  int leaves_per_tree = 250;
};

/// Draws a scene from its parameters; deterministic in the seed.
Scene make_scene(const SceneParams& params, uint64_t seed);

/// What the sensor adds to the geometry: mounting, range limits, noise, intensity scale.
struct SensorModel {
  double height_m = 1.8;
  double max_range_m = 120.0;
  double min_range_m = 0.3;
  double range_noise_m = 0.02;       // Gaussian, along the beam
  double intensity_max = 1.0;        // the sensor's intensity scale (1 for KITTI, 255 for 8-bit)
  double intensity_noise = 0.05;     // relative (multiplicative) Gaussian noise on intensity
  double intensity_half_range_m = 60.0;  // intensity falls to half at this range (see below)
  double dropout = 0.0;              // probability that a beam returns nothing anyway
};

/// Ray-casts every beam of the geometry (each row's elevation x each column's centre azimuth)
/// into the scene and returns the first hit of each beam within range. Intensity is
///   intensity_max * reflectivity * (0.3 + 0.7 cos(incidence)) / (1 + (r / half_range)^2),
/// clamped to [0, intensity_max]. ring = row index, label = 0. Deterministic in the seed.
Result<PointCloud> render_scene(const Scene& scene, const ImageGeometry& geometry,
                                const SensorModel& sensor, uint64_t seed);

/// make_scene + render_scene from one seed: a clean synthetic frame.
Result<PointCloud> simulate_frame(const ImageGeometry& geometry, const SceneParams& params,
                                  const SensorModel& sensor, uint64_t seed);

// ---------------------------------------------------------------------------------------------
// Noise.

enum class NoiseKind {
  rain905,   // scattered near-range drop returns, spray behind vehicles, range-dependent loss
  rain1550,  // strong absorption (fewer, dimmer points with range) + dense dim near clusters
  fog,       // attenuation + a backscatter shell at 1-5 m replacing beams
  snow,      // sparse flakes near the sensor (median 6.5 m) with intensity ~0
  dust,      // a cloud over one azimuth sector at 5-15 m
  emi,       // interference: dim returns anywhere in the field of view at any range
  fault,     // a failing unit: bright returns everywhere, jittered ranges on real points
};

/// The spelling parse_noise_kind accepts ("rain905", "rain1550", "fog", ...).
const char* to_string(NoiseKind kind);
/// Parses a noise name; "rain" is rain905. nullopt for an unknown name.
std::optional<NoiseKind> parse_noise_kind(const std::string& name);
/// Every kind, in declaration order.
std::vector<NoiseKind> noise_kinds();

/// One noise model at one severity in [0, 1] (0: the cloud is returned unchanged).
struct NoiseSpec {
  NoiseKind kind = NoiseKind::rain905;
  double severity = 0.0;
};

/// Parses "kind:severity", e.g. "rain1550:0.3".
Result<NoiseSpec> parse_noise_spec(const std::string& text);

/// Where noise may appear and on what scale.
struct NoiseContext {
  ImageGeometry geometry;      // added returns lie on its beams (row angles) within its FOV
  double intensity_max = 1.0;  // the sensor's intensity scale
  double sensor_height_m = 1.8;  // spray and dust sit on the ground below the sensor
  double max_range_m = 120.0;
  uint64_t seed = 1;
};

/// Per-point labels in the output of apply_noise (for an input cloud without labels).
enum NoiseLabel : uint32_t {
  kLabelOriginal = 0,      // an original point, unchanged
  kLabelRainDrop = 1,      // added: return from a rain drop
  kLabelSpray = 2,         // added: spray thrown up behind a vehicle
  kLabelDropped = 3,       // reserved: dropped points are removed, counted in NoiseStats
  kLabelFog = 4,           // added: fog backscatter
  kLabelSnow = 5,          // added: snow flake
  kLabelDust = 6,          // added: dust
  kLabelEmi = 7,           // added: interference
  kLabelFault = 8,         // added: fault noise
  kLabelChanged = 9,       // an original point whose intensity or range the model changed
  kLabelRainCluster = 10,  // added: dense dim near-range cluster of 1550 nm rain
};

/// What one application did.
struct NoiseStats {
  uint64_t kept = 0;     // original points in the output (the output's first `kept` points)
  uint64_t changed = 0;  // of those, how many had their intensity or range changed
  uint64_t dropped = 0;  // original points removed (lost to attenuation, replaced by a return)
  uint64_t added = 0;    // noise points appended after the originals
};

/// Applies one noise model. Surviving originals come first, in input order, then the added
/// points. Labels: a surviving original keeps its input label (0 when the input has none),
/// except that a label 0 becomes kLabelChanged when the model changed the point; added points
/// get their model's label. So models chain: a second model keeps the first one's marks.
/// (Input labels such as SemanticKITTI's use the same numbers for classes: then tell originals
/// from added points by position, using stats.kept.) Rings: an input with rings keeps them and
/// added points get their beam's row index. Deterministic in context.seed.
Result<PointCloud> apply_noise(const PointCloud& cloud, const NoiseSpec& spec,
                               const NoiseContext& context, NoiseStats* stats = nullptr);

}  // namespace lidarq
