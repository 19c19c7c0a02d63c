#pragma once
// The evidence study behind docs/EVALUATION.md: which frames it scores (synthetic scenes of the
// sensor presets, real clean frames with noise added, real snow and fog), how each frame is
// scored once per cell size and then re-weighted for every intensity variant without scoring
// again, and the statistics the report is made of. One section per file (sweeps.cpp,
// real_weather.cpp, detection.cpp, defaults.cpp); main.cpp puts the report together.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/baselines.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/plot.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/simulate.hpp"

namespace lidarq::eval {

/// How a frame's per-cell I and mean intensities become a frame score.
struct Variant {
  int cell = 0;            // index into the sensor's cell sweep (0: the preset's default)
  bool intensity = false;  // multiplier on (gamma_ref of the sensor) or off (K = 1)
  double k = 1.0;
  IntensityMode mode = IntensityMode::directional;
  std::string name() const;
};

/// A sensor as the study uses it: its preset, the cell sizes swept and its reference intensity.
struct SensorSetup {
  SensorPreset preset;
  FrameSetup by_elevation;              // the preset's setup, rows from elevation
  std::optional<FrameSetup> by_ring;    // rows from rings, where the preset has a convention
  std::vector<std::pair<int, int>> cells;  // [0] is the preset's default
  double gamma_ref = 1.0;       // median intensity of its clean synthetic frames
  std::string real_folder;      // real clean frames of this sensor under ../shared/data, or ""
  std::string real_suffix;      // their file name ending
  double real_gamma_ref = 1.0;  // median intensity of those real frames
};

/// One frame, scored.
struct Eval {
  std::string sensor;    // preset name
  std::string source;    // "synthetic seed 3", "kitti_hdl64/000002.bin", ...
  std::string kind;      // "clean", a noise name, or a false-positive scene ("fp:...")
  double severity = 0.0;
  bool real = false;     // a real recording underneath (noise possibly added)
  double gamma_ref = 1.0;  // the reference intensity of the frame's own sensor (see evaluate)
  std::vector<FrameScore> by_cell;  // scored with gamma_ref on and k = 1, one per cell size
  BaselineScores baselines;         // on the default cell
  /// The frame score under a variant (NaN when the frame has no score).
  double score(const Variant& v) const;
};

/// Everything the sections share.
struct Study {
  std::filesystem::path data;     // ../shared/data
  std::filesystem::path out;      // docs/: EVALUATION.md and images/eval_*.png
  bool quick = false;             // fewer seeds and severities (a smoke run)
  std::unique_ptr<Scorer> scorer;  // the cpu backend
  std::vector<SensorSetup> sensors;
  std::vector<Eval> evals;  // every scored frame of sweeps and detection
  Variant chosen;           // the intensity defaults the study picks (defaults.cpp)
  std::map<std::string, int> chosen_cell;  // per sensor: index of the chosen cell size
  std::vector<std::string> log;  // lines printed as the study goes

  const SensorSetup& sensor(const std::string& name) const;
  /// The chosen variant with the sensor's chosen cell.
  Variant chosen_for(const std::string& sensor) const;
  std::vector<double> severities() const;
  std::vector<uint64_t> seeds() const;
};

// frames.cpp -----------------------------------------------------------------------------------

/// The scene of seed `seed`: make_scene's layout with the parameters varied by seed (traffic,
/// trees, setback), so clean frames are not one street seen many times.
SceneParams scene_params(uint64_t seed);
/// A clean synthetic frame of the preset.
Result<PointCloud> synthetic_frame(const SensorPreset& preset, const Scene& scene, uint64_t seed);
/// Noise `spec` applied to a cloud seen by the preset, from seed `seed`.
Result<PointCloud> add_noise(const PointCloud& cloud, const SensorPreset& preset,
                             const NoiseSpec& spec, uint64_t seed);
/// The preset `name` and its frame setups, its own cell the only one (callers add more).
Result<SensorSetup> sensor_setup(const std::string& name);
/// Projects by ring where the preset has a mapping and the cloud has rings, else by elevation.
Result<RangeImage> project_for(const PointCloud& cloud, const SensorSetup& sensor);
/// Reads a real frame (KITTI .bin, nuScenes .pcd.bin, RADIATE .csv).
Result<PointCloud> read_real(const std::filesystem::path& path);
/// Sorted files of a folder ending in `suffix`.
std::vector<std::filesystem::path> files_in(const std::filesystem::path& dir,
                                            const std::string& suffix);
/// Median of the intensities of a set of clouds.
double median_intensity(const std::vector<const PointCloud*>& clouds);

/// Projects and scores a cloud at every cell size of the sensor (and its baselines). gamma_ref
/// is that of the sensor that recorded the cloud: a calibration of the simulated sensor for
/// synthetic frames, of the real one (its clean frames' median) for recordings.
Result<Eval> evaluate(Study& study, const SensorSetup& sensor, const PointCloud& cloud,
                      double gamma_ref, bool baselines = true);

/// Renders, adds noise to and scores every frame of the sweeps and the detection study.
Status collect(Study& study);

/// The false-positive scenes the paper names: "close vehicle", "power lines", "vegetation".
std::vector<std::string> false_positive_scenes();
/// The scene of seed `seed` with that element added.
Scene false_positive_scene(const std::string& name, uint64_t seed);

/// Mean over noise models of AUROC(clean vs the model at every severity) for one sensor.
double mean_auroc(const Study& study, const std::string& sensor, const Variant& v);

// stats.cpp ------------------------------------------------------------------------------------

/// Area under the ROC curve: P(anomaly score of a positive > that of a negative), ties 1/2.
double auroc(const std::vector<double>& positives, const std::vector<double>& negatives);
/// The ROC curve's points (false-positive rate, true-positive rate) for every threshold.
void roc_curve(const std::vector<double>& positives, const std::vector<double>& negatives,
               std::vector<double>& fpr, std::vector<double>& tpr);
double pearson(const std::vector<double>& x, const std::vector<double>& y);
double spearman(const std::vector<double>& x, const std::vector<double>& y);
double mean(const std::vector<double>& v);
double median(std::vector<double> v);

// The sections: each returns its markdown and writes its pictures. -----------------------------

std::string severity_sweeps(Study& study);       // sweeps.cpp
std::string choose_defaults(Study& study);       // defaults.cpp (sets study.chosen)
std::string detection_quality(Study& study);     // detection.cpp
std::string false_positives(Study& study);       // detection.cpp
std::string real_snow(Study& study);             // real_weather.cpp
std::string real_fog(Study& study);              // real_weather.cpp
std::string cross_sensor(Study& study);          // cross_sensor.cpp

/// Writes docs/images/<file> and returns its markdown link; a failure becomes a line of the
/// report saying so, not an abort (the tables are the evidence, the pictures a view of them).
std::string save_plot(Study& study, const std::string& file, const plot::LinePlot& plot);
/// Distinct colours for the i-th series of a plot.
plot::Rgb palette(std::size_t i);

}  // namespace lidarq::eval
