#include "verdict_record.hpp"

#include <iostream>

#include "verdict_cli.hpp"

namespace lidarq::cli {

void add_verdict(Json& record, const Verdict& v) {
  record["threshold"] = v.threshold;
  if (v.warn_threshold) record["warn_threshold"] = *v.warn_threshold;
  record["anomalous"] = v.anomalous ? Json(*v.anomalous) : Json(nullptr);
  if (v.percentile) record["percentile"] = number_or_null(*v.percentile);
  if (v.z_score) record["z_score"] = number_or_null(*v.z_score);
  record["level"] = static_cast<int>(v.level);
}

void add_verdict(Json& record, const std::optional<VerdictRule>& rule, const FrameScore* scored) {
  if (!rule) return;
  add_verdict(record, scored ? verdict(*rule, scored->status, scored->score) : judge_failure(*rule));
}

Result<std::optional<VerdictRule>> resolve_verdict_rule(const FrameInputOptions& inputs,
                                                        std::optional<double> threshold,
                                                        const FrameSetup& setup) {
  std::string warning;
  auto rule = verdict_rule_of(inputs.setup.config, threshold, setup, &warning);
  if (!warning.empty()) std::cerr << "lidarq: warning: " << warning << '\n';
  return rule;
}

}  // namespace lidarq::cli
