#include "options.hpp"

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string_view>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lidarq/quote_bytes.hpp"
#include "lidarq/validation_log.hpp"

namespace lidarq::cli {

namespace {

bool validation_requested() {
  const char* env = std::getenv("LIDARQ_VALIDATION");
  return env && *env && std::string_view(env) != "0";
}

}  // namespace

void add_backend_options(CLI::App& app, BackendOptions& o) {
  const char* group = "Backend";
  app.add_option_function<std::string>(
         "--backend", [&o](const std::string& name) { o.backend = parse_backend(name).value(); },
         fmt::format("Scorer backend: {} (default: {}: a hardware Vulkan GPU when there is one, "
                     "else cpu; `lidarq devices` says which and why)",
                     fmt::join(backend_names(), ", "), to_string(o.backend)))
      ->check(CLI::IsMember(backend_names()))
      ->group(group);
  app.add_option("--device", o.device,
                 "Vulkan device by index or name substring (default: $LIDARQ_DEVICE, else the "
                 "best device)")
      ->group(group);
}

void add_projection_option(CLI::App& app, Projection& projection) {
  app.add_option_function<std::string>(
         "--projection",
         [&projection](const std::string& name) { projection = parse_projection(name).value(); },
         "Where clouds are projected: host, device (the Vulkan device, --backend vulkan), auto "
         "(default: the device on a hardware GPU with shaderFloat64, else the host); range "
         "images and captures are never projected")
      ->check(CLI::IsMember({"host", "device", "auto"}))
      ->group("Backend");
}

Result<bool> use_device_projection(Projection projection, const FallbackScorer& scorer,
                                   const FrameSetup& setup) {
  if (projection != Projection::device)
    return setup.rows_from == RowsFrom::elevation && scorer.projects_on_device(projection);
  if (setup.rows_from != RowsFrom::elevation)
    return fail(Errc::invalid_argument,
                "--projection device: rows from rings are projected on the host (use "
                "--projection host or auto)");
  if (scorer.on_fallback()) return false;  // Vulkan could not be made: cpu, as --backend auto
  if (scorer.backend() != Backend::vulkan)
    return fail(Errc::invalid_argument,
                fmt::format("--projection device needs --backend vulkan (the {} backend "
                            "projects on the host)", to_string(scorer.backend())));
  if (!scorer.projects_on_device(projection))
    return fail(Errc::invalid_argument,
                fmt::format("--projection device: {} has no shaderFloat64", scorer.device()));
  return true;
}

void add_frame_input_options(CLI::App& app, FrameInputOptions& o) {
  add_setup_options(app, o.setup);
  app.add_option("--topic", o.bag.topic,
                 "PointCloud2 topic of a bag (default: its only one; with several, the error "
                 "lists them)");
}

void add_scoring_options(CLI::App& app, ScoringOptions& o) {
  add_frame_input_options(app, o);
  add_backend_options(app, o.backend);
}

namespace {

int print_error(const std::string& message, ExitCode code) {
  std::cerr << "lidarq: " << quote_bytes(message) << '\n';  // a path in it may be any bytes
  return code;
}

}  // namespace

int usage_error(const std::string& message) { return print_error(message, kExitUsage); }

int failed(const std::string& message) { return print_error(message, kExitFailed); }

ScorerOptions scorer_options(const BackendOptions& options) {
  ScorerOptions so;
  so.device = options.device;
  if (validation_requested()) so.validation = std::make_shared<ValidationLog>();
  return so;
}

int report_validation(const ScorerOptions& so, int code) {
  if (so.validation && so.validation->count() > 0) {
    for (const auto& m : so.validation->messages()) std::cerr << "lidarq: validation: " << m << '\n';
    return kExitValidation;
  }
  return code;
}

void print_fallback_warning(FallbackScorer& scorer) {
  if (auto w = scorer.take_warning()) std::cerr << "lidarq: warning: " << *w << '\n';
}

Result<std::unique_ptr<FallbackScorer>> make_cli_scorer(const BackendOptions& options,
                                                        const ScorerOptions& so) {
  FallbackOptions fo;
  fo.fallback = options.fallback;
  fo.scorer = so;
  auto made = FallbackScorer::create(options.backend, std::move(fo));
  if (made) print_fallback_warning(**made);
  return made;
}

int run_with_scorer(const BackendOptions& options,
                    const std::function<int(FallbackScorer&)>& body) {
  const ScorerOptions so = scorer_options(options);
  int code = kExitOk;
  {
    auto made = make_cli_scorer(options, so);
    if (!made) {
      std::cerr << "lidarq: " << made.error().message << '\n';
      return kExitFailed;
    }
    code = body(**made);
    print_fallback_warning(**made);
  }  // the scorer is gone: messages of device and instance teardown are in the log now
  return report_validation(so, code);
}

}  // namespace lidarq::cli
