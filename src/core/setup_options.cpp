// The table of setup options: one name per option (the long option without dashes), parsed
// from text the same way whether it comes from a command line, a config file or a keyword
// argument, and written back as text that parses to the same value.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "lidarq/frame_setup.hpp"

namespace lidarq {

namespace {

Result<int> parse_int(const std::string& name, const std::string& s) {
  int v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc{} || end != s.data() + s.size())
    return fail(Errc::invalid_argument, fmt::format("{} '{}' is not an integer", name, s));
  return v;
}

Result<double> parse_double(const std::string& name, const std::string& s) {
  char* end = nullptr;
  const double v = s.empty() ? NAN : std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    return fail(Errc::invalid_argument, fmt::format("{} '{}' is not a number", name, s));
  return v;
}

Result<bool> parse_bool(const std::string& name, const std::string& s) {
  std::string t = s;
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "true" || t == "1" || t == "yes" || t == "on") return true;
  if (t == "false" || t == "0" || t == "no" || t == "off") return false;
  return fail(Errc::invalid_argument, fmt::format("{} '{}' is not true or false", name, s));
}

template <class T>
Status set_parsed(std::optional<T>& field, Result<T> value) {
  if (!value) return value.error();
  field = std::move(value).value();
  return {};
}

template <class T>
Status set_named(std::optional<T>& field, std::optional<T> value, const std::string& name,
                 const std::string& s, const char* choices) {
  if (!value)
    return fail(Errc::invalid_argument, fmt::format("{} '{}' is not {}", name, s, choices));
  field = *value;
  return {};
}

std::string number_text(double v) { return fmt::format("{}", v); }

}  // namespace

const char* to_string(RowsFrom r) { return r == RowsFrom::ring ? "ring" : "elevation"; }

std::optional<RowsFrom> parse_rows_from(const std::string& s) {
  if (s == "elevation") return RowsFrom::elevation;
  if (s == "ring") return RowsFrom::ring;
  return std::nullopt;
}

std::optional<CellSize> parse_cell(std::string_view s) {
  const auto x = s.find_first_of("xX");
  if (x == std::string_view::npos) return std::nullopt;
  auto number = [](std::string_view t) -> std::optional<int> {
    int v = 0;
    auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc{} || end != t.data() + t.size()) return std::nullopt;
    return v;
  };
  auto a = number(s.substr(0, x));
  auto b = number(s.substr(x + 1));
  if (!a || !b) return std::nullopt;
  return CellSize{*a, *b};
}

const std::vector<std::string>& setup_option_names() {
  static const std::vector<std::string> names = {
      "sensor", "elevations", "rows",   "cols",      "fov-up", "fov-down",
      "az-min", "az-max",     "rows-from", "labels", "fields", "cell",
      "weights", "gamma-ref", "k",      "empty-cells", "intensity", "intensity-field",
      "extrinsic"};
  return names;
}

bool is_setup_option(const std::string& name) {
  const auto& names = setup_option_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

Status set_option(SetupOptions& o, const std::string& name, const std::string& v) {
  if (name == "sensor") { o.sensor = v; return {}; }
  if (name == "elevations") { o.elevations = v; return {}; }
  if (name == "rows") return set_parsed(o.rows, parse_int(name, v));
  if (name == "cols") return set_parsed(o.cols, parse_int(name, v));
  if (name == "fov-up") return set_parsed(o.fov_up, parse_double(name, v));
  if (name == "fov-down") return set_parsed(o.fov_down, parse_double(name, v));
  if (name == "az-min") return set_parsed(o.az_min, parse_double(name, v));
  if (name == "az-max") return set_parsed(o.az_max, parse_double(name, v));
  if (name == "rows-from") return set_named(o.rows_from, parse_rows_from(v), name, v, "elevation or ring");
  if (name == "labels") return set_parsed(o.labels, parse_bool(name, v));
  if (name == "fields") return set_named(o.fields, parse_bin_fields(v), name, v, "xyzi or xyzir");
  if (name == "cell")
    return set_named(o.cell, parse_cell(v), name, v, "AxB (rows x columns, e.g. 4x64)");
  if (name == "weights")
    return set_named(o.weights, parse_weights(v), name, v, "inverse-square or uniform");
  if (name == "gamma-ref") return set_parsed(o.gamma_ref, parse_double(name, v));
  if (name == "k") return set_parsed(o.k, parse_double(name, v));
  if (name == "empty-cells")
    return set_named(o.empty_cells, parse_empty_cells(v), name, v, "skip or zero");
  if (name == "intensity")
    return set_named(o.intensity, parse_intensity_mode(v), name, v, "directional or paper");
  if (name == "intensity-field") {
    if (v.empty()) return fail(Errc::invalid_argument, "intensity-field is empty");
    o.intensity_field = v;
    return {};
  }
  if (name == "extrinsic")
    return set_named(o.extrinsic, parse_extrinsic(v), name, v,
                     "\"x y z roll pitch yaw\" (m, deg) or a rigid row-major 4x4 matrix");
  return fail(Errc::invalid_argument,
              fmt::format("unknown setup option '{}' (known: {})", name,
                          fmt::join(setup_option_names(), ", ")));
}

std::vector<std::pair<std::string, std::string>> option_texts(const SetupOptions& o) {
  std::vector<std::pair<std::string, std::string>> out;
  auto text = [&](const char* name, const auto& field, auto&& format) {
    if (field) out.emplace_back(name, format(*field));
  };
  auto same = [](const std::string& s) { return s; };
  auto integer = [](int v) { return std::to_string(v); };
  text("sensor", o.sensor, same);
  text("elevations", o.elevations, same);
  text("rows", o.rows, integer);
  text("cols", o.cols, integer);
  text("fov-up", o.fov_up, number_text);
  text("fov-down", o.fov_down, number_text);
  text("az-min", o.az_min, number_text);
  text("az-max", o.az_max, number_text);
  text("rows-from", o.rows_from, [](RowsFrom r) { return std::string(to_string(r)); });
  text("labels", o.labels, [](bool b) { return std::string(b ? "true" : "false"); });
  text("fields", o.fields, [](BinFields f) { return std::string(to_string(f)); });
  text("cell", o.cell, [](CellSize c) { return fmt::format("{}x{}", c.rows, c.cols); });
  text("weights", o.weights, [](Weights w) { return std::string(to_string(w)); });
  text("gamma-ref", o.gamma_ref, number_text);
  text("k", o.k, number_text);
  text("empty-cells", o.empty_cells, [](EmptyCells e) { return std::string(to_string(e)); });
  text("intensity", o.intensity, [](IntensityMode m) { return std::string(to_string(m)); });
  text("intensity-field", o.intensity_field, same);
  text("extrinsic", o.extrinsic, [](const Extrinsic& e) { return to_text(e); });
  return out;
}

SetupOptions merge(const SetupOptions& over, const SetupOptions& under) {
  SetupOptions m;
  auto pick = [](const auto& a, const auto& b) { return a ? a : b; };
  m.sensor = pick(over.sensor, under.sensor);
  m.elevations = pick(over.elevations, under.elevations);
  m.elevation_table = pick(over.elevation_table, under.elevation_table);
  m.rows = pick(over.rows, under.rows);
  m.cols = pick(over.cols, under.cols);
  m.fov_up = pick(over.fov_up, under.fov_up);
  m.fov_down = pick(over.fov_down, under.fov_down);
  m.az_min = pick(over.az_min, under.az_min);
  m.az_max = pick(over.az_max, under.az_max);
  m.rows_from = pick(over.rows_from, under.rows_from);
  m.labels = pick(over.labels, under.labels);
  m.fields = pick(over.fields, under.fields);
  m.cell = pick(over.cell, under.cell);
  m.weights = pick(over.weights, under.weights);
  m.gamma_ref = pick(over.gamma_ref, under.gamma_ref);
  m.k = pick(over.k, under.k);
  m.empty_cells = pick(over.empty_cells, under.empty_cells);
  m.intensity = pick(over.intensity, under.intensity);
  m.intensity_field = pick(over.intensity_field, under.intensity_field);
  m.extrinsic = pick(over.extrinsic, under.extrinsic);
  return m;
}

}  // namespace lidarq
