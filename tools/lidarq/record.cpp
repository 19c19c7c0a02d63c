#include "record.hpp"

#include <cmath>

#include "lidarq/frame_setup.hpp"
#include "lidarq/trouble_map.hpp"

namespace lidarq::cli {

Json number_or_null(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

namespace {

void add_backend_choice(Json& record, const BackendChoice& choice) {
  record["backend_choice"] = {{"requested", to_string(choice.requested)},
                              {"reason", choice.reason}};
}

Json numbers_or_nulls(const std::vector<double>& values) {
  Json out = Json::array();
  for (double v : values) out.push_back(number_or_null(v));
  return out;
}

}  // namespace

Json frame_record(const std::string& source, const FrameScore& frame, const PointCounts& counts,
                  const ScoreContext& context) {
  const MetricConfig& config = *context.config;
  Json r;
  r["source"] = source;
  r["status"] = to_string(frame.status);
  r["score"] = frame.score ? number_or_null(*frame.score) : Json(nullptr);
  r["grid"] = {{"rows", frame.grid.rows},
               {"cols", frame.grid.cols},
               {"cell_rows", frame.grid.cell_rows},
               {"cell_cols", frame.grid.cell_cols}};
  r["cells_occupied"] = frame.cells_occupied;
  r["points_in"] = counts.points_in;
  r["points_used"] = counts.points_used;
  r["points_dropped"] = {{"out_of_fov", counts.out_of_fov}, {"invalid", counts.invalid}};
  r["backend"] = to_string(context.backend);
  r["device"] = context.device;
  r["projection"] = context.device_projection ? "device" : "host";
  if (context.choice) add_backend_choice(r, *context.choice);
  if (config.gamma_ref)
    r["intensity_multiplier"] = {
        {"gamma_ref", *config.gamma_ref}, {"scale", config.k}, {"mode", to_string(config.intensity)}};
  else
    r["intensity_multiplier"] = "off";
  r["weights"] = to_string(config.weights);
  r["empty_cells"] = to_string(config.empty_cells);
  if (context.setup) add_provenance(r, *context.setup);
  if (context.cells) {
    r["cells"] = {{"n", frame.n},
                  {"moran", numbers_or_nulls(frame.moran)},
                  {"multiplier", numbers_or_nulls(frame.multiplier)},
                  {"mean_intensity", numbers_or_nulls(frame.mean_intensity)}};
  }
  return r;
}

Json error_record(const std::string& source, const Error& error, const Json* setup,
                  const BackendChoice* choice) {
  Json r;
  r["source"] = source;
  r["status"] = "error";
  r["error"] = quote_bytes(error.message);  // UTF-8 for the JSON, whatever a path in it holds
  r["error_code"] = errc_name(error.code);
  if (choice) add_backend_choice(r, *choice);
  if (setup) add_provenance(r, *setup);
  return r;
}

void add_input_findings(Json& record, const SetupFrame& frame, const FrameScore& score,
                        const MetricConfig& config) {
  Json warnings = Json::array();
  for (const FrameWarning& w : frame.warnings)
    warnings.push_back({{"kind", w.kind}, {"message", quote_bytes(w.message)}});
  record["warnings"] = std::move(warnings);
  if (score.n.empty()) return;  // no per-cell values: nothing to locate
  const TroubleMap m = trouble_map(score, frame.image, config);
  const std::array<const char*, 3> bands{"ground", "horizon", "sky"};
  Json by_band = Json::object();
  for (std::size_t b = 0; b < bands.size(); ++b) by_band[bands[b]] = number_or_null(m.low_by_band[b]);
  Json low = Json::array(), none = Json::array();
  for (int s = 0; s < kSectors; ++s) {
    low.push_back(number_or_null(m.low_by_sector[s]));
    none.push_back(number_or_null(m.no_return_by_sector[s]));
  }
  record["trouble"] = {{"low_cells", m.low_cells},
                       {"low_by_sector", std::move(low)},
                       {"low_by_band", std::move(by_band)},
                       {"no_return_by_sector", std::move(none)},
                       {"summary", trouble_phrase(m)}};
}

void add_provenance(Json& record, const Json& setup) {
  record["setup"] = setup;
  record["lidarq_version"] = lidarq_version();
}

}  // namespace lidarq::cli
