// The synthetic road scene and the ray caster that renders it for a sensor geometry.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "lidarq/simulate.hpp"
#include "sim/random.hpp"

namespace lidarq {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;
constexpr double kNoHit = std::numeric_limits<double>::infinity();

struct Vec3 {
  double x, y, z;
};
double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// The nearest hit along a ray so far: distance, unit normal and reflectivity of the surface.
struct Hit {
  double t = kNoHit;
  Vec3 normal{0, 0, 1};
  double reflectivity = 0;
  void offer(double t_new, const Vec3& n, double rho) {
    if (t_new < t) {
      t = t_new;
      normal = n;
      reflectivity = rho;
    }
  }
};

// Slab test; the normal is that of the face the ray enters through.
void hit_box(const Vec3& o, const Vec3& d, const SceneBox& b, double t_min, Hit& hit) {
  double t_near = -kNoHit, t_far = kNoHit;
  int axis = -1;
  const double lo[3] = {b.x0, b.y0, b.z0}, hi[3] = {b.x1, b.y1, b.z1};
  const double oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z};
  for (int a = 0; a < 3; ++a) {
    if (dd[a] == 0.0) {
      if (oo[a] < lo[a] || oo[a] > hi[a]) return;
      continue;
    }
    double t0 = (lo[a] - oo[a]) / dd[a], t1 = (hi[a] - oo[a]) / dd[a];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      axis = a;
    }
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return;
  }
  if (axis < 0 || t_near < t_min || t_near >= hit.t) return;
  Vec3 n{0, 0, 0};
  (axis == 0 ? n.x : axis == 1 ? n.y : n.z) = dd[axis] > 0 ? -1.0 : 1.0;
  hit.offer(t_near, n, b.reflectivity);
}

// A vertical cylinder from the ground to its height; its top is never seen from 1.8 m
// against a 6 m pole, so it has no cap.
void hit_pole(const Vec3& o, const Vec3& d, const ScenePole& p, double t_min, Hit& hit) {
  const double ox = o.x - p.x, oy = o.y - p.y;
  const double a = d.x * d.x + d.y * d.y;
  if (a == 0.0) return;
  const double b = ox * d.x + oy * d.y;
  const double c = ox * ox + oy * oy - p.radius * p.radius;
  const double disc = b * b - a * c;
  if (disc < 0.0) return;
  const double t = (-b - std::sqrt(disc)) / a;
  if (t < t_min || t >= hit.t) return;
  const double z = o.z + t * d.z;
  if (z < 0.0 || z > p.height) return;
  const Vec3 n{(ox + t * d.x) / p.radius, (oy + t * d.y) / p.radius, 0.0};
  hit.offer(t, n, p.reflectivity);
}

// The entry distance of a ray into a sphere, or infinity.
double sphere_entry(const Vec3& o, const Vec3& d, const SceneSphere& s) {
  const Vec3 oc{o.x - s.x, o.y - s.y, o.z - s.z};
  const double b = dot(oc, d);
  const double c = dot(oc, oc) - s.radius * s.radius;
  const double disc = b * b - c;
  if (disc < 0.0) return kNoHit;
  const double sq = std::sqrt(disc);
  if (-b + sq < 0.0) return kNoHit;  // behind the sensor
  return -b - sq;
}

void hit_tree(const Vec3& o, const Vec3& d, const SceneTree& tree, double t_min, Hit& hit) {
  if (sphere_entry(o, d, tree.crown) >= hit.t) return;
  for (const SceneSphere& leaf : tree.leaves) {
    const double t = sphere_entry(o, d, leaf);
    if (t < t_min || t >= hit.t) continue;
    const Vec3 p{o.x + t * d.x, o.y + t * d.y, o.z + t * d.z};
    const Vec3 n{(p.x - leaf.x) / leaf.radius, (p.y - leaf.y) / leaf.radius,
                 (p.z - leaf.z) / leaf.radius};
    hit.offer(t, n, leaf.reflectivity);
  }
}

Hit cast(const Scene& scene, const Vec3& o, const Vec3& d, double t_min) {
  Hit hit;
  if (scene.has_ground && d.z < 0.0) hit.offer(-o.z / d.z, Vec3{0, 0, 1}, scene.ground_reflectivity);
  for (const SceneBox& b : scene.boxes) hit_box(o, d, b, t_min, hit);
  for (const ScenePole& p : scene.poles) hit_pole(o, d, p, t_min, hit);
  for (const SceneTree& t : scene.trees) hit_tree(o, d, t, t_min, hit);
  return hit;
}

// Buildings along one side of the road (side = +1 left, -1 right): a row of boxes of random
// length, depth and height with gaps between some of them.
void add_buildings(const SceneParams& p, double side, sim::Random& rng, Scene& scene) {
  double x = -p.extent_m - rng.uniform(0.0, 10.0);
  while (x < p.extent_m) {
    const double length = rng.uniform(10.0, 30.0);
    const double facade = p.setback_m + rng.uniform(0.0, 3.0);
    const double depth = rng.uniform(8.0, 15.0);
    SceneBox b;
    b.x0 = x;
    b.x1 = x + length;
    b.y0 = side > 0 ? facade : -facade - depth;
    b.y1 = side > 0 ? facade + depth : -facade;
    b.z0 = 0.0;
    b.z1 = rng.uniform(5.0, 20.0);
    b.reflectivity = rng.uniform(0.3, 0.7);
    scene.boxes.push_back(b);
    x += length + (rng.chance(0.5) ? rng.uniform(2.0, 10.0) : 0.0);
  }
}

// Vehicles in the four lanes (centres +-1.75, +-5.25 m for the default road), at least 6 m
// from the sensor along the road and 2 m apart in a lane; one in ten is a truck.
void add_vehicles(const SceneParams& p, sim::Random& rng, Scene& scene) {
  const double lane = p.road_half_width_m / 2.0;
  const double lanes[4] = {-1.5 * lane, -0.5 * lane, 0.5 * lane, 1.5 * lane};
  std::vector<SceneBox> placed;
  for (int i = 0; i < p.vehicles; ++i) {
    for (int attempt = 0; attempt < 50; ++attempt) {
      const bool truck = rng.chance(0.1);
      const double length = truck ? rng.uniform(10.0, 14.0) : rng.uniform(4.0, 5.0);
      const double width = truck ? 2.5 : rng.uniform(1.7, 2.0);
      const double height = truck ? rng.uniform(3.2, 4.0) : rng.uniform(1.4, 1.8);
      const double yc = lanes[rng.below(4)] + rng.normal(0.0, 0.2);
      const double xc = rng.uniform(-p.extent_m * 0.6, p.extent_m * 0.6);
      SceneBox b{xc - length / 2, xc + length / 2, yc - width / 2, yc + width / 2, 0.0, height,
                 rng.uniform(0.2, 0.9)};
      if (b.x1 > -6.0 && b.x0 < 6.0) continue;
      const bool clash = std::any_of(placed.begin(), placed.end(), [&](const SceneBox& q) {
        return b.x0 < q.x1 + 2.0 && q.x0 < b.x1 + 2.0 && b.y0 < q.y1 && q.y0 < b.y1;
      });
      if (clash) continue;
      placed.push_back(b);
      break;
    }
  }
  scene.boxes.insert(scene.boxes.end(), placed.begin(), placed.end());
}

void add_poles(const SceneParams& p, sim::Random& rng, Scene& scene) {
  if (!(p.pole_spacing_m > 0.0)) return;
  for (const double side : {1.0, -1.0}) {
    for (double x = -p.extent_m + rng.uniform(0.0, p.pole_spacing_m); x < p.extent_m;
         x += p.pole_spacing_m) {
      scene.poles.push_back(ScenePole{x, side * (p.road_half_width_m + 0.5), 0.12, 7.0, 0.4});
    }
  }
}

// Trees on the pavement between kerb and facades: a trunk and a crown of small leaf clumps
// placed uniformly in a sphere, so a beam through the crown may hit a leaf or pass on.
void add_trees(const SceneParams& p, sim::Random& rng, Scene& scene) {
  const double pavement = std::max(0.5, p.setback_m - p.road_half_width_m - 2.0);
  for (int i = 0; i < p.trees; ++i) {
    const double side = rng.chance(0.5) ? 1.0 : -1.0;
    SceneTree tree;
    tree.crown.x = rng.uniform(-60.0, 60.0);
    tree.crown.y = side * (p.road_half_width_m + 1.0 + rng.uniform(0.0, pavement));
    tree.crown.radius = rng.uniform(1.5, 2.5);
    tree.crown.z = tree.crown.radius + rng.uniform(1.5, 3.0);
    scene.poles.push_back(ScenePole{tree.crown.x, tree.crown.y, 0.15, tree.crown.z, 0.3});
    while (static_cast<int>(tree.leaves.size()) < p.leaves_per_tree) {
      const double lx = rng.uniform(-1, 1), ly = rng.uniform(-1, 1), lz = rng.uniform(-1, 1);
      if (lx * lx + ly * ly + lz * lz > 1.0) continue;
      const double leaf = rng.uniform(0.05, 0.15);
      const double reach = tree.crown.radius - leaf;
      tree.leaves.push_back(SceneSphere{tree.crown.x + reach * lx, tree.crown.y + reach * ly,
                                        tree.crown.z + reach * lz, leaf,
                                        rng.uniform(0.2, 0.5)});
    }
    scene.trees.push_back(std::move(tree));
  }
}

Status validate(const SensorModel& s) {
  auto bad = [](const char* what, double v) {
    return fail(Errc::invalid_argument, fmt::format("sensor model: {} = {} is out of range", what, v));
  };
  if (!(s.height_m > 0.0) || !std::isfinite(s.height_m)) return bad("height_m", s.height_m);
  if (!(s.min_range_m >= 0.0)) return bad("min_range_m", s.min_range_m);
  if (!(s.max_range_m > s.min_range_m) || !std::isfinite(s.max_range_m))
    return bad("max_range_m", s.max_range_m);
  if (!(s.range_noise_m >= 0.0) || !std::isfinite(s.range_noise_m))
    return bad("range_noise_m", s.range_noise_m);
  if (!(s.intensity_max > 0.0) || !std::isfinite(s.intensity_max))
    return bad("intensity_max", s.intensity_max);
  if (!(s.intensity_noise >= 0.0) || !std::isfinite(s.intensity_noise))
    return bad("intensity_noise", s.intensity_noise);
  if (!(s.intensity_half_range_m > 0.0)) return bad("intensity_half_range_m", s.intensity_half_range_m);
  if (!(s.dropout >= 0.0 && s.dropout <= 1.0)) return bad("dropout", s.dropout);
  return {};
}

}  // namespace

Scene make_scene(const SceneParams& params, uint64_t seed) {
  sim::Random rng(seed, /*stream=*/0);
  Scene scene;
  add_buildings(params, 1.0, rng, scene);
  add_buildings(params, -1.0, rng, scene);
  add_vehicles(params, rng, scene);
  add_poles(params, rng, scene);
  add_trees(params, rng, scene);
  return scene;
}

Result<PointCloud> render_scene(const Scene& scene, const ImageGeometry& geometry,
                                const SensorModel& sensor, uint64_t seed) {
  LIDARQ_TRY(validate(geometry));
  LIDARQ_TRY(validate(sensor));
  sim::Random rng(seed, /*stream=*/1);
  PointCloud cloud;
  cloud.reserve(static_cast<std::size_t>(geometry.pixels()));
  const Vec3 origin{0.0, 0.0, sensor.height_m};
  for (int u = 0; u < geometry.rows; ++u) {
    const double el = geometry.row_angle(u) * kRad;
    for (int v = 0; v < geometry.cols; ++v) {
      const double az = geometry.col_angle(v) * kRad;
      const Vec3 d{std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
      const Hit hit = cast(scene, origin, d, sensor.min_range_m);
      if (hit.t > sensor.max_range_m) continue;
      if (sensor.dropout > 0.0 && rng.chance(sensor.dropout)) continue;
      const double r = hit.t + rng.normal(0.0, sensor.range_noise_m);
      if (!(r > sensor.min_range_m)) continue;
      const double cos_inc = std::abs(dot(d, hit.normal));
      const double falloff = 1.0 / (1.0 + std::pow(r / sensor.intensity_half_range_m, 2));
      const double rel = hit.reflectivity * (0.3 + 0.7 * cos_inc) * falloff *
                         (1.0 + rng.normal(0.0, sensor.intensity_noise));
      const double gamma = sensor.intensity_max * std::clamp(rel, 0.0, 1.0);
      cloud.push_back(static_cast<float>(d.x * r), static_cast<float>(d.y * r),
                      static_cast<float>(d.z * r), static_cast<float>(gamma));
      cloud.ring.push_back(static_cast<uint16_t>(u));
      cloud.label.push_back(kLabelOriginal);
    }
  }
  return cloud;
}

Result<PointCloud> simulate_frame(const ImageGeometry& geometry, const SceneParams& params,
                                  const SensorModel& sensor, uint64_t seed) {
  return render_scene(make_scene(params, seed), geometry, sensor, seed);
}

}  // namespace lidarq
