// The keyword options of a Python call beyond the frame setup, read by the CLI's own option
// code (tools/lidarq/options.cpp, source_frames.cpp, verdict_cli.cpp) so that they mean what
// scan's flags mean: how containers are read (--topic, --port, --meta, --calibration,
// --return, --cut-azimuth, and whatever source option the CLI adds) and the verdicts
// (--threshold, a calibration in --config), each taken from the config file when the call
// leaves it out, as scan takes them.

#include <algorithm>
#include <array>

#include <pybind11/stl.h>

#include <fmt/format.h>

#include "bindings.hpp"
#include "options.hpp"
#include "source_frames.hpp"
#include "verdict_cli.hpp"

namespace lidarq::python {

namespace {

// Options a config file written for the CLI may hold that a Scorer takes as its arguments.
constexpr std::array<const char*, 3> kScorerKeys{"backend", "device", "cells"};

// scan's frame input and source options plus --threshold, on one CLI11 app. Built in place
// (the app holds pointers into it), never moved.
struct CallParser {
  CLI::App app{"lidarq", "lidarq"};
  cli::FrameInputOptions inputs;
  cli::SourceCli sources;
  double threshold = 0;
  std::array<std::string, kScorerKeys.size()> ignored;

  CallParser() {
    cli::add_frame_input_options(app, inputs);
    cli::add_source_options(app, sources);
    app.add_option("--threshold", threshold);
    for (std::size_t i = 0; i < kScorerKeys.size(); ++i)
      app.add_option(std::string("--") + kScorerKeys[i], ignored[i]);
  }

  // Parses `--name=text` for each option; the config file then fills the ones left out.
  Status parse(const OptionTexts& setup, const OptionTexts& source, const std::string& config,
               std::optional<double> given_threshold) {
    std::vector<std::string> args;
    for (const auto* list : {&setup, &source})
      for (const auto& [name, text] : *list) args.push_back("--" + name + "=" + text);
    if (given_threshold) args.push_back(fmt::format("--threshold={}", *given_threshold));
    std::reverse(args.begin(), args.end());  // CLI11 takes them reversed
    try {
      app.parse(args);
    } catch (const CLI::ParseError& e) {
      return fail(Errc::invalid_argument, e.what());
    }
    inputs.setup.config = config;
    if (!config.empty()) LIDARQ_TRY(cli::apply_config_file(app, config));
    return {};
  }
};

}  // namespace

std::vector<std::string> source_option_names() {
  CallParser p;
  std::vector<std::string> out;
  for (const CLI::Option* opt : p.app.get_options()) {
    const std::string name = opt->get_single_name();
    if (opt->get_lnames().empty() || is_setup_option(name) || name == "help" ||
        name == "config" || name == "threshold")
      continue;
    if (std::find(kScorerKeys.begin(), kScorerKeys.end(), name) != kScorerKeys.end()) continue;
    out.push_back(name);
  }
  return out;
}

std::vector<std::string> scorer_config_keys() {
  std::vector<std::string> keys(kScorerKeys.begin(), kScorerKeys.end());
  keys.push_back("threshold");
  for (auto& name : source_option_names()) keys.push_back(std::move(name));
  return keys;
}

Result<CallOptions> call_options(const OptionTexts& setup, const OptionTexts& source,
                                 const std::string& config, std::optional<double> threshold,
                                 const std::optional<CalibrationEntries>& calibration,
                                 const FrameSetup& resolved) {
  CallParser p;
  LIDARQ_TRY(p.parse(setup, source, config, threshold));
  CallOptions out;
  auto sources = cli::source_options(p.sources, p.inputs);
  if (!sources) return sources.error();
  out.sources = std::move(sources).value();
  out.source_args = source_args(p.app);
  if (cli::given(p.app, "--threshold")) out.threshold = p.threshold;
  if (calibration) {  // a fleet worker: the client read the config file
    auto rule = verdict_rule(out.threshold, calibration, config);
    if (!rule) return rule.error();
    out.verdicts = std::move(rule).value();
    return out;
  }
  auto rule = cli::verdict_rule_of(config, out.threshold, resolved, &out.warning);
  if (!rule) return rule.error();
  out.verdicts = std::move(rule).value();
  auto entries = config_calibration(config);
  if (!entries) return entries.error();
  out.calibration = std::move(entries).value();
  return out;
}

Result<std::optional<CalibrationEntries>> config_calibration(const std::string& config) {
  if (config.empty()) return std::optional<CalibrationEntries>{};
  auto file = read_config_file(config);
  if (!file) return file.error();
  auto calibration = read_calibration(*file);
  if (!calibration) return calibration.error();
  if (!*calibration) return std::optional<CalibrationEntries>{};
  return std::optional<CalibrationEntries>{calibration_entries(**calibration)};
}

Result<std::optional<VerdictRule>> verdict_rule(std::optional<double> threshold,
                                                const std::optional<CalibrationEntries>& calibration,
                                                const std::string& config) {
  std::optional<Calibration> read;
  if (calibration) {
    auto c = read_calibration(ConfigFile{config.empty() ? "--config" : config, *calibration});
    if (!c) return c.error();
    read = std::move(c).value();
  }
  return make_verdict_rule(read, threshold);
}

OptionTexts source_args(const CLI::App& app) {
  OptionTexts out;
  for (const auto& name : source_option_names()) {
    const CLI::Option* opt = app.get_option_no_throw("--" + name);
    if (opt && opt->count() > 0 && !opt->results().empty())
      out.emplace_back(name, opt->results().back());
  }
  return out;
}

}  // namespace lidarq::python
