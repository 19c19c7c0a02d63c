#include "verdict_cli.hpp"

#include <fmt/format.h>

#include "lidarq/quote_bytes.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq::cli {

Result<std::optional<VerdictRule>> verdict_rule_of(const std::string& config_file,
                                                   std::optional<double> threshold,
                                                   const FrameSetup& setup, std::string* warning) {
  std::optional<Calibration> calibration;
  if (!config_file.empty()) {
    auto file = read_config_file(config_file);
    if (!file) return file.error();
    auto read = read_calibration(*file);
    if (!read) return read.error();
    calibration = std::move(read).value();
  }
  if (calibration && warning && sensor_preset(calibration->model).ok() &&
      calibration->model != setup.sensor)
    *warning = fmt::format(
        "{}: the calibration is for sensor {}, this run's is {}: nominal scores differ by "
        "sensor and setup, so its thresholds and percentiles are another unit's",
        quote_bytes(config_file), calibration->model, setup.sensor);
  return make_verdict_rule(calibration, threshold);
}

}  // namespace lidarq::cli
