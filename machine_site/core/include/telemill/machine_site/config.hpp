#pragma once
// Set-up parameters of the machine-site core. Validated once by
// validate_core_config (throws std::invalid_argument naming the field); the
// cycle code then trusts them.

#include <cstdint>

#include "telemill/core/profile.hpp"

namespace telemill::machine_site {

struct CoreConfig {
  std::uint32_t machine_id{1};
  double servo_rate_hz{1000.0};
  double status_rate_hz{50.0};
  // Constant latency between a stream's first arrival and its first playout,
  // machine clock. Negative means "auto" (see PlayoutLatencyChooser).
  double playout_latency_s{0.3};
  // A setpoint that arrives more than this after it was due (relative to the
  // stream's first setpoint) is stale. Negative: equal to the playout latency.
  double stale_after_s{-1.0};
  // The first setpoint of a fresh stream must be within this many steps of
  // the machine's commanded position on every axis.
  double jump_tolerance_steps{1.0};
  // Accepted stream periods.
  double min_period_s{0.0};  // 0: one servo period
  double max_period_s{1.0};
  // Source-time spacing may differ from period*Δsequence by this fraction.
  double period_tolerance{0.05};
  // Backlash compensation: on by default; slews at these fractions of the
  // axis speed and acceleration limits (LinuxCNC uses half of each).
  bool backlash_compensation{true};
  double backlash_speed_fraction{0.5};
  double backlash_accel_fraction{0.5};
  // The catch-up after a servo stall (catchup.hpp) moves the motor off the
  // path and back within these fractions of the axis limits. Its change of
  // speed per servo period, 10 a_max x 1 ms, is a third of the path's own
  // change at a 30 Hz knot (a_max x 33 ms), which the motors follow.
  double catchup_speed_fraction{1.0};
  double catchup_accel_fraction{10.0};
  // When the backend reports lost steps (only a simulator can), fault.
  bool fault_on_lost_steps{true};
};

// Throws std::invalid_argument("<field>: <problem>") for a bad value, or for a
// profile the core cannot run (non-finite or non-positive limits, empty envelope).
void validate_core_config(const CoreConfig& cfg, const MachineProfile& profile);

}  // namespace telemill::machine_site
