// `lidarq score`: reads, projects and scores each file, printing one JSON record per file.

#include <algorithm>
#include <iostream>
#include <memory>
#include <variant>

#include "commands.hpp"
#include "lidarq/input_checks.hpp"
#include "frame_loader.hpp"
#include "output.hpp"
#include "record.hpp"
#include "verdict_record.hpp"
#include "warning_log.hpp"
#include "source_frames.hpp"

namespace lidarq::cli {

namespace {

struct ScoreOptions {
  ScoringOptions scoring;
  Projection projection = Projection::automatic;
  SourceCli sources;
  bool cells = false;
  std::string output;
  std::optional<double> threshold;
  std::vector<std::string> files;
};

constexpr const char* kFooter = R"(Records: one JSON object per line and per FILE, in order, on stdout (or in --output,
written to FILE.tmp and renamed when the batch is done):
  {"source", "status": "ok" | "no_returns" | "non_finite", "score" (null unless ok), "grid",
   "cells_occupied", "points_in", "points_used", "points_dropped": {"out_of_fov", "invalid"},
   "backend", "device", "projection" ("device" or "host": what built the image),
   "intensity_multiplier" ({"gamma_ref", "scale", "mode"}, or "off" without --gamma-ref),
   "weights", "empty_cells", "setup" (every setting that made the score:
   "sensor", "beams", "rows", "cols", "fov_up", "fov_down", "az_min", "az_max", "cell",
   "weights", "intensity", "gamma_ref", "k", "empty_cells", "rows_from", "fields"),
   "lidarq_version", "cells" (with --cells: "n", "moran", "multiplier" (K),
   "mean_intensity", row-major, null for empty cells), "labels" (with --labels: points per
   class, {"<class>": count}), "warnings" ([{"kind", "message"}]: the input checks, also
   printed on stderr once per kind per run), "trouble" ("low_cells", "low_by_sector" (8),
   "low_by_band" ({"ground", "horizon", "sky"}), "no_return_by_sector" (8), "summary");
   docs/METRIC.md sections 9 and 10}
With a threshold (--threshold T, or the calibration `lidarq calibrate --out` wrote into
--config) every record also says "threshold", "warn_threshold" (a calibration with two
rates), "anomalous" (score below the threshold), "percentile" and "z_score" (where it falls
among the calibration's nominal scores) and "level" (ROS DiagnosticStatus: 0 OK, 1 WARN below
the warn threshold, 2 ERROR below the threshold or non-finite, 3 STALE no returns or an error).
A file that cannot be scored gives {"source", "status": "error", "error", "error_code",
"setup", "lidarq_version"} and a line "lidarq: <file>: <problem>" on stderr; the other files
are still scored. Lower scores are more anomalous.

Setup: command line > --config FILE > --sensor preset > the default, the hdl64 preset (its
4x64 cell included): `lidarq score FILE` is `lidarq score --sensor hdl64 FILE`, and its
records say "sensor": "hdl64". Without --sensor, --rows/--fov-up/--fov-down describe uniform
rows of your own ("sensor": "custom"), as does --elevations FILE.

Files: .bin (float32 x y z intensity; .pcd.bin and --fields xyzir add a ring), .csv/.txt
(x,y,z,intensity[,ring]), .pcd, .ply, .npy ((rows, cols, 2) range and intensity; rows and
cols come from the array, the angles from the geometry options), and containers of many
frames: packet captures (.pcap, .pcapng: Velodyne VLP-16/VLP-32C/HDL-32E, Ouster with its
metadata JSON), scored as each frame's native image (rows = beams, columns = firings), one
record per frame with "frame_index", "timestamp", "sensor", "completeness" and "warnings".

Exit status: 0 every file scored (no_returns and non_finite included), 1 a file failed or
no scorer could be made, 2 bad options, 3 Vulkan validation messages (LIDARQ_VALIDATION=1).)";

// Everything fixed for the batch.
struct Batch {
  FrameSetup setup;
  Json setup_json;  // every record's "setup"
  bool cells = false;
  std::optional<VerdictRule> verdicts;
  WarningLog* warnings = nullptr;  // one stderr line per kind per run
  SourceOptions sources;
  bool device_projection = false;  // plain files' clouds are projected by the scorer
};

Result<Json> score_frame(const std::string& path, const Batch& batch, FallbackScorer& scorer,
                         Result<SetupFrame>& frame) {
  const MetricConfig& config = batch.setup.metric;
  if (!frame) return frame.error();
  // A cloud left unprojected (for_each_frame's keep_points; containers come as images).
  const bool points = batch.device_projection && frame->cloud && frame->image.range.empty();
  ScoredFrame frame_score;
  if (points) {
    auto ticket = scorer.start_points(*frame, batch.setup.geometry, config);
    if (ticket) frame_score = scorer.collect_frame(*ticket);
    else frame_score.score = ticket.error();
  } else {
    frame_score = scorer.score_frame(frame->image, config);
  }
  print_fallback_warning(scorer);  // once, at the switch
  const Result<FrameScore>& scored = frame_score.score;
  if (!scored) return scored.error().with_context(path);
  // The input checks need the projection's statistics, known only now.
  if (points) frame->warnings = check_cloud(*frame->cloud, batch.setup, frame->stats);
  const ProjectionStats& stats = frame->stats;
  const PointCounts counts{stats.points_in, stats.points_used, stats.out_of_fov, stats.invalid};
  if (scored->status == FrameStatus::non_finite)
    std::cerr << "lidarq: " << quote_bytes(path)
              << ": warning: a cell's value is not finite (corrupt intensity or range?); score "
                 "null\n";
  Json record = frame_record(path, *scored, counts,
                             {&config, frame_score.backend, frame_score.device, &scorer.choice(),
                              batch.cells, &batch.setup_json, frame_score.device_projection});
  if (frame->cloud) add_label_counts(record, *frame->cloud);
  add_verdict(record, batch.verdicts, &*scored);
  add_input_findings(record, *frame, *scored, config);
  batch.warnings->note(path, frame->warnings);
  return record;
}

std::string dump(const Json& record) {
  // Paths need not be UTF-8; replace what is not rather than throw.
  return record.dump(-1, ' ', false, Json::error_handler_t::replace);
}

int run_score(ScoreOptions& o) {
  Batch batch;
  auto setup = resolve_scoring_options(o.scoring, o.files);
  if (!setup) return usage_error(setup.error().message);
  batch.setup = std::move(setup).value();
  batch.setup_json = setup_json(batch.setup);
  batch.cells = o.cells;
  auto verdicts = resolve_verdict_rule(o.scoring, o.threshold, batch.setup);
  if (!verdicts) return usage_error(verdicts.error().message);
  batch.verdicts = std::move(verdicts).value();
  WarningLog warnings;
  batch.warnings = &warnings;
  auto sources = source_options(o.sources, o.scoring);
  if (!sources) return usage_error(sources.error().message);
  batch.sources = std::move(sources).value();

  JsonlSink sink;
  if (auto ok = sink.open(o.output); !ok) {
    std::cerr << "lidarq: " << ok.error().message << '\n';
    return kExitFailed;
  }
  return run_with_scorer(o.scoring.backend, [&](FallbackScorer& scorer) {
    auto on_device = use_device_projection(o.projection, scorer, batch.setup);
    if (!on_device) return usage_error(on_device.error().message);
    batch.device_projection = *on_device;
    int failed = 0;
    bool write_failed = false;
    for (const auto& path : o.files) {
      for_each_frame(path, batch.setup, batch.sources, 0, [&](InputFrame& frame) {
        auto record = score_frame(path, batch, scorer, frame.image);
        if (!record) {
          ++failed;
          std::cerr << "lidarq: " << record.error().message << '\n';
        }
        Json out = record ? *record
                          : error_record(path, record.error(), &batch.setup_json, &scorer.choice());
        if (!record) add_verdict(out, batch.verdicts, nullptr);
        add_source_fields(out, frame);
        batch.warnings->note(path, frame.warnings);  // a capture's or bag's own, once a kind
        auto ok = sink.write(dump(out));
        if (!ok) {
          std::cerr << "lidarq: " << ok.error().message << '\n';
          write_failed = true;
        }
        return !write_failed;
      }, batch.device_projection);
      if (write_failed) return static_cast<int>(kExitFailed);
    }
    if (auto ok = sink.commit(); !ok) {
      std::cerr << "lidarq: " << ok.error().message << '\n';
      return static_cast<int>(kExitFailed);
    }
    return static_cast<int>(failed > 0 ? kExitFailed : kExitOk);
  });
}

}  // namespace

Command add_score_command(CLI::App& parent) {
  auto o = std::make_shared<ScoreOptions>();
  CLI::App* app = parent.add_subcommand("score", "Score LiDAR frames, one JSON line per file");
  app->footer(kFooter);
  add_scoring_options(*app, o->scoring);
  add_projection_option(*app, o->projection);
  add_source_options(*app, o->sources);
  app->add_flag("--cells", o->cells, "Include the per-cell arrays in each record")
      ->group("Output");
  app->add_option("--output", o->output, "Write the JSON Lines to FILE instead of stdout")
      ->group("Output");
  app->add_option("--threshold", o->threshold,
                  "Judge each frame: anomalous below T, level 2 (ERROR); overrides the "
                  "calibration of --config")
      ->group("Output");
  app->add_option("FILE", o->files, "Frames to score (.bin, .pcd.bin, .csv, .txt, .pcd, .ply, .npy, .pcap, .pcapng)")
      ->required();
  return {app, [o] { return run_score(*o); }};
}

}  // namespace lidarq::cli
