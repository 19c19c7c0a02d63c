// Config files: TOML or JSON objects of option values, keys the long options without dashes.
// Read into text values, so each goes through the same parser as a command line's.

#include <cctype>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "lidarq/frame_setup.hpp"
#include "lidarq/quote_bytes.hpp"

namespace lidarq {

namespace {

using Entries = decltype(ConfigFile::entries);

std::string lowercase_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// One TOML value as option text; nullopt for tables and other values no option takes.
std::optional<std::string> toml_scalar(const toml::node& node) {
  if (auto v = node.as_string()) return v->get();
  if (auto v = node.as_integer()) return std::to_string(v->get());
  if (auto v = node.as_floating_point()) return fmt::format("{}", v->get());
  if (auto v = node.as_boolean()) return v->get() ? "true" : "false";
  return std::nullopt;
}

Result<Entries> read_toml(const std::string& path) {
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    return fail(Errc::parse, fmt::format("{}: line {}: {}", quote_bytes(path),
                                         e.source().begin.line, quote_bytes(e.description())));
  }
  Entries out;
  for (const auto& [key, node] : table) {
    std::vector<std::string> values;
    if (auto array = node.as_array()) {
      for (const auto& item : *array) {
        auto v = toml_scalar(item);
        if (!v)
          return fail(Errc::parse, fmt::format("{}: {}: not a list of values", quote_bytes(path),
                                               quote_bytes(key.str(), kQuotedBytes)));
        values.push_back(*v);
      }
    } else {
      auto v = toml_scalar(node);
      if (!v)
        return fail(Errc::parse,
                    fmt::format("{}: {}: a table is not an option value", quote_bytes(path),
                                quote_bytes(key.str(), kQuotedBytes)));
      values.push_back(*v);
    }
    out.emplace_back(std::string(key.str()), std::move(values));
  }
  return out;
}

// One JSON value as option text; nullopt for objects and null.
std::optional<std::string> json_scalar(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return v.dump();
  return std::nullopt;
}

Result<Entries> read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io, quote_bytes(path) + ": cannot open");
  auto doc = nlohmann::ordered_json::parse(in, nullptr, false);
  if (doc.is_discarded()) return fail(Errc::parse, quote_bytes(path) + ": not valid JSON");
  if (!doc.is_object()) return fail(Errc::parse, quote_bytes(path) + ": not a JSON object of option values");
  Entries out;
  for (const auto& [key, value] : doc.items()) {
    std::vector<std::string> values;
    if (value.is_array()) {
      for (const auto& item : value) {
        auto v = json_scalar(item);
        if (!v) return fail(Errc::parse, fmt::format("{}: {}: not a list of values", quote_bytes(path),
                                             quote_bytes(key, kQuotedBytes)));
        values.push_back(*v);
      }
    } else {
      auto v = json_scalar(value);
      if (!v) return fail(Errc::parse, fmt::format("{}: {}: not an option value", quote_bytes(path),
                                           quote_bytes(key, kQuotedBytes)));
      values.push_back(*v);
    }
    out.emplace_back(key, std::move(values));
  }
  return out;
}

}  // namespace

Result<ConfigFile> read_config_file(const std::string& path) {
  const std::string ext = lowercase_extension(path);
  Result<Entries> entries =
      ext == ".json"   ? read_json(path)
      : ext == ".toml" ? read_toml(path)
                       : Result<Entries>(fail(Errc::invalid_argument,
                                              quote_bytes(path) + ": a config file must end .toml or .json"));
  if (!entries) return entries.error();
  return ConfigFile{path, std::move(entries).value()};
}

}  // namespace lidarq
