// The monitor's debounced state machine (include/lidarq/monitor.hpp, src/monitor/README.md).

#include <cmath>

#include <fmt/format.h>

#include "lidarq/monitor.hpp"

namespace lidarq {

const char* to_string(HealthState s) {
  switch (s) {
    case HealthState::unknown: return "unknown";
    case HealthState::nominal: return "nominal";
    case HealthState::degraded: return "degraded";
    case HealthState::no_returns: return "no_returns";
    case HealthState::fault: return "fault";
  }
  return "?";
}

DiagnosticLevel diagnostic_level(HealthState s) {
  switch (s) {
    case HealthState::nominal: return DiagnosticLevel::ok;
    case HealthState::degraded:
    case HealthState::fault: return DiagnosticLevel::error;
    case HealthState::unknown:
    case HealthState::no_returns: return DiagnosticLevel::stale;
  }
  return DiagnosticLevel::stale;
}

HealthThresholds thresholds_of(const VerdictRule& rule, HealthThresholds base) {
  base.enter_below = rule.error_below;
  base.exit_above = rule.warn_below.value_or(rule.error_below);
  return base;
}

Status validate(const HealthThresholds& t) {
  if (!std::isfinite(t.enter_below) || !std::isfinite(t.exit_above))
    return fail(Errc::invalid_argument, "monitor thresholds must be finite");
  if (t.exit_above < t.enter_below)
    return fail(Errc::invalid_argument,
                fmt::format("exit threshold {} is below the enter threshold {} (T_exit must be "
                            ">= T_enter, or the state would flap)",
                            t.exit_above, t.enter_below));
  if (t.enter_frames < 1 || t.exit_frames < 1 || t.no_returns_frames < 1 || t.returns_frames < 1)
    return fail(Errc::invalid_argument, "monitor debounce counts must be >= 1");
  return {};
}

HealthState HealthTracker::update(const FrameEvidence& e) {
  using Kind = FrameEvidence::Kind;
  switch (e.kind) {
    case Kind::scored:
      blocked_streak_ = 0;
      ++returns_streak_;
      low_streak_ = e.score < t_.enter_below ? low_streak_ + 1 : 0;
      good_streak_ = e.score > t_.exit_above ? good_streak_ + 1 : 0;
      break;
    case Kind::non_finite:
      // Corrupt cells (NaN or infinite ranges or intensities) are not a healthy frame: they
      // count towards degraded and break a recovery streak.
      blocked_streak_ = 0;
      ++returns_streak_;
      ++low_streak_;
      good_streak_ = 0;
      break;
    case Kind::no_returns:
      ++blocked_streak_;
      returns_streak_ = low_streak_ = good_streak_ = 0;
      break;
    case Kind::failed:
      // No backend could score the frame: the monitor cannot vouch for the sensor, so say so at
      // once, and decide afresh (like at start-up) from the next frame that has evidence.
      blocked_streak_ = returns_streak_ = low_streak_ = good_streak_ = 0;
      state_ = HealthState::fault;
      return state_;
  }

  if (e.kind == Kind::no_returns) {
    // One empty frame (a dropped packet burst) changes nothing; a run of them is a blocked sensor.
    if (blocked_streak_ >= t_.no_returns_frames) state_ = HealthState::no_returns;
    return state_;
  }
  const bool low = e.kind == Kind::non_finite || e.score < t_.enter_below;
  switch (state_) {
    case HealthState::unknown:
    case HealthState::fault:
      // The first evidence decides without debounce: a wrong "degraded" costs D_exit frames,
      // while waiting D_enter frames to leave unknown would delay every start-up.
      state_ = low ? HealthState::degraded : HealthState::nominal;
      break;
    case HealthState::nominal:
      if (low_streak_ >= t_.enter_frames) state_ = HealthState::degraded;
      break;
    case HealthState::degraded:
      if (good_streak_ >= t_.exit_frames) state_ = HealthState::nominal;
      break;
    case HealthState::no_returns:
      // A sensor that was blocked is not trusted at once: it leaves through degraded unless the
      // frames since the blockage already make a full recovery streak.
      if (returns_streak_ >= t_.returns_frames)
        state_ = good_streak_ >= t_.exit_frames ? HealthState::nominal : HealthState::degraded;
      break;
  }
  return state_;
}

}  // namespace lidarq
