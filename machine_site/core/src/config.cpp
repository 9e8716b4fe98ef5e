#include "telemill/machine_site/config.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace telemill::machine_site {
namespace {

[[noreturn]] void bad(const std::string& field, const std::string& what) {
  throw std::invalid_argument("machine site: " + field + ": " + what);
}

void positive(const std::string& field, double v) {
  if (!std::isfinite(v) || v <= 0.0) bad(field, "must be finite and > 0, got " + std::to_string(v));
}

}  // namespace

void validate_core_config(const CoreConfig& cfg, const MachineProfile& profile) {
  positive("servo_rate_hz", cfg.servo_rate_hz);
  if (cfg.servo_rate_hz > 100000.0) bad("servo_rate_hz", "above 100 kHz is not supported");
  positive("status_rate_hz", cfg.status_rate_hz);
  if (cfg.status_rate_hz > cfg.servo_rate_hz) bad("status_rate_hz", "must not exceed servo_rate_hz");
  if (!std::isfinite(cfg.playout_latency_s) || cfg.playout_latency_s > 60.0) {
    bad("playout_latency_s", "must be finite and <= 60 s (negative means auto)");
  }
  if (!std::isfinite(cfg.stale_after_s) || cfg.stale_after_s > 60.0) {
    bad("stale_after_s", "must be finite and <= 60 s (negative means: the playout latency)");
  }
  positive("jump_tolerance_steps", cfg.jump_tolerance_steps);
  if (!std::isfinite(cfg.min_period_s) || cfg.min_period_s < 0.0) bad("min_period_s", "must be >= 0");
  positive("max_period_s", cfg.max_period_s);
  if (cfg.min_period_s > cfg.max_period_s) bad("min_period_s", "must not exceed max_period_s");
  if (!std::isfinite(cfg.period_tolerance) || cfg.period_tolerance < 0.0 || cfg.period_tolerance >= 0.5) {
    bad("period_tolerance", "must be in [0, 0.5)");
  }
  positive("backlash_speed_fraction", cfg.backlash_speed_fraction);
  positive("backlash_accel_fraction", cfg.backlash_accel_fraction);
  positive("catchup_speed_fraction", cfg.catchup_speed_fraction);
  positive("catchup_accel_fraction", cfg.catchup_accel_fraction);
  const char* names[3] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    const AxisProfile& a = profile.axis[i];
    const std::string p = "profile " + profile.name + ": axis." + names[i] + ".";
    if (!std::isfinite(a.min_mm) || !std::isfinite(a.max_mm) || a.min_mm >= a.max_mm) {
      bad(p + "min_mm/max_mm", "envelope must be finite and non-empty");
    }
    positive(p + "max_speed_mm_s", a.max_speed_mm_s);
    positive(p + "max_accel_mm_s2", a.max_accel_mm_s2);
    positive(p + "steps_per_mm", a.steps_per_mm);
    if (!std::isfinite(a.backlash_mm) || a.backlash_mm < 0.0) bad(p + "backlash_mm", "must be >= 0");
  }
}

}  // namespace telemill::machine_site
