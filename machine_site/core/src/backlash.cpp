#include "telemill/machine_site/backlash.hpp"

#include <algorithm>
#include <cmath>

#include "telemill/machine_site/slew.hpp"

namespace telemill::machine_site {

BacklashCompensator::BacklashCompensator(const std::array<Axis, 3>& axes, bool enabled)
    : ax_(axes), enabled_(enabled) {}

void BacklashCompensator::reset(const std::array<double, 3>& c_mm) noexcept {
  for (std::size_t i = 0; i < 3; ++i) {
    dir_[i] = 1;
    extreme_mm_[i] = c_mm[i];
    offset_[i] = enabled_ ? 0.5 * ax_[i].backlash_mm : 0.0;
    vel_[i] = 0.0;
  }
}

bool BacklashCompensator::slewing(int axis) const noexcept {
  const auto u = static_cast<std::size_t>(axis);
  return enabled_ && std::fabs(offset_[u] - dir_[u] * 0.5 * ax_[u].backlash_mm) > 1e-12;
}

const std::array<double, 3>& BacklashCompensator::update(const std::array<double, 3>& c_mm, double dt_s) noexcept {
  if (!enabled_) return offset_;
  for (std::size_t i = 0; i < 3; ++i) {
    const Axis& a = ax_[i];
    if (a.backlash_mm <= 0.0) continue;
    // Direction tracking with a dead band.
    if (dir_[i] > 0) {
      if (c_mm[i] > extreme_mm_[i]) extreme_mm_[i] = c_mm[i];
      if (c_mm[i] < extreme_mm_[i] - a.deadband_mm) {
        dir_[i] = -1;
        extreme_mm_[i] = c_mm[i];
      }
    } else {
      if (c_mm[i] < extreme_mm_[i]) extreme_mm_[i] = c_mm[i];
      if (c_mm[i] > extreme_mm_[i] + a.deadband_mm) {
        dir_[i] = 1;
        extreme_mm_[i] = c_mm[i];
      }
    }
    // Trapezoidal slew of the offset toward its target.
    slew_toward(dir_[i] * 0.5 * a.backlash_mm, a.speed_mm_s, a.accel_mm_s2, dt_s, offset_[i], vel_[i]);
  }
  return offset_;
}

}  // namespace telemill::machine_site
