// A FrameSetup as JSON: the "setup" object of every record (what produced the score), and the
// form a setup travels in to another process (a fleet runner's workers).

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "lidarq/frame_setup.hpp"

namespace lidarq {

namespace {

using Json = nlohmann::ordered_json;

Json setup_object(const FrameSetup& s) {
  const ImageGeometry& g = s.geometry;
  const MetricConfig& m = s.metric;
  Json j;
  j["sensor"] = s.sensor;
  j["beams"] = s.beams;
  j["rows"] = g.rows;
  j["cols"] = g.cols;
  j["fov_up"] = g.el_max_deg;
  j["fov_down"] = g.el_min_deg;
  j["az_min"] = g.az_min_deg;
  j["az_max"] = g.az_max_deg;
  j["cell"] = fmt::format("{}x{}", m.cell_rows, m.cell_cols);
  j["weights"] = to_string(m.weights);
  j["intensity"] = to_string(m.intensity);
  j["gamma_ref"] = m.gamma_ref ? Json(*m.gamma_ref) : Json(nullptr);
  j["k"] = m.k;
  j["empty_cells"] = to_string(m.empty_cells);
  j["rows_from"] = to_string(s.rows_from);
  j["fields"] = s.fields ? to_string(*s.fields) : "auto";
  if (s.beams == "table") j["elevations"] = g.row_elevation_deg;
  // Only when set, so the records of a setup without them read as before.
  if (!s.intensity_field.empty()) j["intensity_field"] = s.intensity_field;
  if (s.extrinsic) j["extrinsic"] = s.extrinsic->matrix;
  return j;
}

Result<std::string> text_of(const Json& j, const char* key) {
  if (!j.contains(key)) return fail(Errc::parse, fmt::format("setup: no \"{}\"", key));
  const Json& v = j[key];
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) return fmt::format("{}", v.get<double>());
  return fail(Errc::parse, fmt::format("setup: \"{}\" is not a string or number", key));
}

}  // namespace

std::string to_json(const FrameSetup& setup) { return setup_object(setup).dump(); }

Result<FrameSetup> frame_setup_from_json(const std::string& text) {
  const Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail(Errc::parse, "setup: not a JSON object");
  SetupRequest request;
  SetupOptions& o = request.flags;
  auto beams = text_of(j, "beams");
  auto sensor = text_of(j, "sensor");
  if (!beams) return beams.error();
  if (!sensor) return sensor.error();
  if (*beams == "table") {
    if (!j.contains("elevations") || !j["elevations"].is_array())
      return fail(Errc::parse, "setup: beams \"table\" without \"elevations\"");
    std::vector<double> t;
    for (const auto& e : j["elevations"]) {
      if (!e.is_number()) return fail(Errc::parse, "setup: \"elevations\" holds a non-number");
      t.push_back(e.get<double>());
    }
    o.elevation_table = std::move(t);
  } else if (*sensor != kCustomSensor) {
    o.sensor = *sensor;
  }
  // The values named like their options, through the same parser.
  const std::pair<const char*, const char*> keys[] = {
      {"rows", "rows"},       {"cols", "cols"},          {"fov_up", "fov-up"},
      {"fov_down", "fov-down"}, {"az_min", "az-min"},    {"az_max", "az-max"},
      {"cell", "cell"},       {"weights", "weights"},    {"intensity", "intensity"},
      {"k", "k"},             {"empty_cells", "empty-cells"}, {"rows_from", "rows-from"}};
  for (const auto& [key, option] : keys) {
    auto v = text_of(j, key);
    if (!v) return v.error();
    if (auto ok = set_option(o, option, *v); !ok) return ok.error().with_context("setup");
  }
  // A preset's own rows (a beam table) are not overridable; its uniform rows are.
  if (*beams == "preset") o.rows.reset();
  if (!j.contains("gamma_ref")) return fail(Errc::parse, "setup: no \"gamma_ref\"");
  if (!j["gamma_ref"].is_null()) {
    auto v = text_of(j, "gamma_ref");
    if (!v) return v.error();
    LIDARQ_TRY(set_option(o, "gamma-ref", *v));
  }
  auto fields = text_of(j, "fields");
  if (!fields) return fields.error();
  if (*fields != "auto") LIDARQ_TRY(set_option(o, "fields", *fields));
  if (j.contains("intensity_field")) {
    auto v = text_of(j, "intensity_field");
    if (!v) return v.error();
    LIDARQ_TRY(set_option(o, "intensity-field", *v));
  }
  if (j.contains("extrinsic")) {
    const Json& e = j["extrinsic"];
    if (!e.is_array() || e.size() != 16)
      return fail(Errc::parse, "setup: \"extrinsic\" is not 16 numbers");
    std::string text;
    for (const auto& v : e) {
      if (!v.is_number()) return fail(Errc::parse, "setup: \"extrinsic\" holds a non-number");
      text += fmt::format("{} ", v.get<double>());
    }
    if (auto ok = set_option(o, "extrinsic", text); !ok) return ok.error().with_context("setup");
  }
  return make_frame_setup(request);
}

}  // namespace lidarq
