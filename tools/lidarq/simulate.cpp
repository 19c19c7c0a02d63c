// `lidarq simulate`: a labelled synthetic frame of a sensor preset (the ray-cast road scene of
// simulate.hpp) with noise models applied in order, or the same noise added to a real frame
// (--input). For trying the metric on a condition one has no recording of, and for tests.

#include <cstdio>
#include <fstream>
#include <iostream>
#include <variant>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "commands.hpp"
#include "lidarq/io.hpp"
#include "lidarq/labels.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/simulate.hpp"

namespace lidarq::cli {

namespace {

struct SimulateOptions {
  std::string sensor = kDefaultSensor;  // the one default, as for every command
  std::vector<std::string> noise;
  uint64_t seed = 1;
  std::string out;
  std::string labels;
  std::string format;  // empty: from the extension of --out
  std::string input;
  std::string input_labels;
};

constexpr const char* kFooter = R"(The clean frame is the ray-cast road scene of docs/SIMULATION.md seen by the preset's beams
(scene and sensor noise drawn from --seed); each --noise KIND:SEVERITY (severity 0..1; kinds
rain905 (or rain), rain1550, fog, snow, dust, emi, fault) is applied in the order given, each
from its own seed. Labels (--labels, SemanticKITTI layout: one uint32 per point): 0 original,
1 rain drop, 2 spray, 4 fog, 5 snow, 6 dust, 7 interference, 8 fault, 9 changed original,
10 1550 nm rain cluster. With --input the originals keep the input's labels
(--input-labels), else 0/9.)";

// The format named by --format, or the one --out's extension implies.
Result<std::string> output_format(const SimulateOptions& o) {
  std::string f = o.format;
  if (f.empty()) {
    const auto dot = o.out.rfind('.');
    f = dot == std::string::npos ? "" : o.out.substr(dot + 1);
  }
  if (f == "bin" || f == "pcd" || f == "ply" || f == "csv") return f;
  return fail(Errc::invalid_argument,
              fmt::format("{}: cannot tell the output format (--format bin|pcd|ply|csv)", o.out));
}

Status write_cloud(const std::string& path, const std::string& format, const PointCloud& c) {
  if (format == "pcd") return write_pcd(path, c);
  if (format == "ply") return write_ply(path, c);
  if (format == "csv") return write_csv(path, c);
  return write_bin(path, c, BinFields::xyzi);
}

// The SemanticKITTI layout read_labels reads: one little-endian uint32 per point.
Status write_labels(const std::string& path, const std::vector<uint32_t>& labels) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return fail(Errc::io, path + ": cannot open for writing");
  out.write(reinterpret_cast<const char*>(labels.data()),
            static_cast<std::streamsize>(labels.size() * sizeof(uint32_t)));
  if (!out) return fail(Errc::io, path + ": write failed");
  return {};
}

// The frame noise is added to: the preset's synthetic scene, or --input.
Result<PointCloud> base_frame(const SimulateOptions& o, const FrameSetup& setup) {
  if (o.input.empty()) {
    SensorModel sensor;
    sensor.intensity_max = setup.intensity_max;
    return simulate_frame(setup.geometry, SceneParams{}, sensor, o.seed);
  }
  auto frame = read_frame(o.input);
  if (!frame) return frame.error();
  auto* cloud = std::get_if<PointCloud>(&frame.value());
  if (!cloud) return fail(Errc::invalid_argument, o.input + ": a range image cannot take noise");
  if (!o.input_labels.empty()) LIDARQ_TRY(attach_labels(*cloud, o.input_labels));
  return std::move(*cloud);
}

int run_simulate(const SimulateOptions& o) {
  SetupRequest request;
  request.flags.sensor = o.sensor;
  auto setup = make_frame_setup(request);
  if (!setup) return usage_error(setup.error().message);
  std::vector<NoiseSpec> specs;
  for (const auto& text : o.noise) {
    auto spec = parse_noise_spec(text);
    if (!spec) return usage_error(fmt::format("--noise {}: {}", text, spec.error().message));
    specs.push_back(*spec);
  }
  auto format = output_format(o);
  if (!format) return usage_error(format.error().message);

  auto cloud = base_frame(o, *setup);
  if (!cloud) {
    std::cerr << "lidarq: " << cloud.error().message << "\n";
    return kExitFailed;
  }
  PointCloud frame = std::move(cloud).value();
  NoiseContext context;
  context.geometry = setup->geometry;
  context.intensity_max = setup->intensity_max;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    // A stream per position, so "--noise rain --noise emi" does not reuse one sequence twice.
    context.seed = o.seed * 1000003u + i + 1;
    NoiseStats stats;
    auto noisy = apply_noise(frame, specs[i], context, &stats);
    if (!noisy) {
      std::cerr << "lidarq: " << noisy.error().message << "\n";
      return kExitFailed;
    }
    frame = std::move(noisy).value();
    std::cerr << fmt::format("{}:{}: kept {}, changed {}, dropped {}, added {}\n",
                             to_string(specs[i].kind), specs[i].severity, stats.kept,
                             stats.changed, stats.dropped, stats.added);
  }
  if (frame.label.empty()) frame.label.assign(frame.size(), kLabelOriginal);

  // Written under a temporary name and renamed, so a failed run leaves no half file behind.
  const std::string tmp = o.out + ".tmp";
  if (auto ok = write_cloud(tmp, *format, frame); !ok) {
    std::remove(tmp.c_str());
    std::cerr << "lidarq: " << ok.error().message << "\n";
    return kExitFailed;
  }
  if (std::rename(tmp.c_str(), o.out.c_str()) != 0) {
    std::cerr << "lidarq: " << o.out << ": cannot rename " << tmp << " into place\n";
    return kExitFailed;
  }
  if (!o.labels.empty()) {
    if (auto ok = write_labels(o.labels, frame.label); !ok) {
      std::cerr << "lidarq: " << ok.error().message << "\n";
      return kExitFailed;
    }
  }
  std::cerr << fmt::format("{}: {} points ({} format)\n", o.out, frame.size(), *format);
  return kExitOk;
}

}  // namespace

Command add_simulate_command(CLI::App& parent) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* app = parent.add_subcommand(
      "simulate", "Write a synthetic (or real, --input) frame with noise models applied, and "
                  "its per-point labels");
  app->footer(kFooter);
  app->add_option("--sensor", o->sensor, fmt::format("Sensor preset: {}", fmt::join(sensor_names(), ", ")))
      ->capture_default_str();
  app->add_option("--noise", o->noise, "KIND:SEVERITY, repeatable, applied in order");
  app->add_option("--seed", o->seed, "Seed of the scene and of every noise model")
      ->capture_default_str();
  app->add_option("--out", o->out, "Output frame")->required();
  app->add_option("--labels", o->labels, "Also write per-point labels (.label, uint32 each)");
  app->add_option("--format", o->format, "bin, pcd, ply or csv (default: from --out)")
      ->check(CLI::IsMember({"bin", "pcd", "ply", "csv"}));
  app->add_option("--input", o->input, "Add the noise to this frame instead of a synthetic one")
      ->check(CLI::ExistingFile);
  app->add_option("--input-labels", o->input_labels, "SemanticKITTI .label file of --input")
      ->check(CLI::ExistingFile);
  return {app, [o] { return run_simulate(*o); }};
}

}  // namespace lidarq::cli
