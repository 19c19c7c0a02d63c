#include "options.hpp"

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string_view>

#include <fmt/format.h>
#include <fmt/ranges.h>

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
  app.add_option("--backend", o.backend,
                 fmt::format("Scorer backend: {}", fmt::join(scorer_backends(), ", ")))
      ->capture_default_str()->group(group);
  app.add_option("--device", o.device,
                 "Vulkan device by index or name substring (default: $LIDARQ_DEVICE, else the "
                 "best device)")
      ->group(group);
}

Status check_backend(const BackendOptions& o) {
  const auto names = scorer_backends();
  if (std::find(names.begin(), names.end(), o.backend) != names.end()) return {};
  return fail(Errc::invalid_argument,
              fmt::format("--backend '{}' is not one of: {}", o.backend, fmt::join(names, ", ")));
}

void add_frame_input_options(CLI::App& app, FrameInputOptions& o) {
  add_setup_options(app, o.setup);
}

void add_scoring_options(CLI::App& app, ScoringOptions& o) {
  add_frame_input_options(app, o);
  add_backend_options(app, o.backend);
}

namespace {

int print_error(const std::string& message, ExitCode code) {
  std::cerr << "lidarq: " << message << '\n';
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

int run_with_scorer(const BackendOptions& options, const std::function<int(Scorer&)>& body) {
  const ScorerOptions so = scorer_options(options);
  int code = kExitOk;
  {
    auto made = make_scorer(options.backend, so);
    if (!made) {
      std::cerr << "lidarq: " << made.error().message << '\n';
      return kExitFailed;
    }
    std::unique_ptr<Scorer> scorer = std::move(made).value();
    code = body(*scorer);
  }  // the scorer is gone: messages of device and instance teardown are in the log now
  return report_validation(so, code);
}

}  // namespace lidarq::cli
