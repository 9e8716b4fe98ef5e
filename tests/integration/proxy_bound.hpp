#pragma once
// The proxy bound of docs/proxy-bound.md for a shipped profile and its drive:
// per axis one step + the chord of a servo period across a setpoint + the
// motor's following error; as a distance, the norm over the three axes.

#include <cmath>
#include <string>

#include "telemill/core/profile.hpp"
#include "telemill/machine_site/drive_config.hpp"
#include "telemill/machine_site/stepper_axis.hpp"

namespace telemill::testing {

inline double proxy_bound_mm(const std::string& profile_name, double servo_s = 1e-3) {
  const MachineProfile profile = machine_profile_by_name(profile_name);
  const machine_site::SimDriveConfig drive =
      machine_site::load_drive_config(machine_site::default_drive_file(profile), profile);
  const double period_s = profile.update_period_s();
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    const machine_site::StepperAxisParams& a = drive.axis[i];
    const double a_max = profile.axis[i].max_accel_mm_s2;
    const double chord_steps = a_max * period_s * servo_s / 4.0 * a.steps_per_mm();
    const double steps = 1.0 + chord_steps + machine_site::following_error_steps(a, a_max, period_s);
    const double mm = steps / a.steps_per_mm();
    sum_sq += mm * mm;
  }
  return std::sqrt(sum_sq);
}

}  // namespace telemill::testing
