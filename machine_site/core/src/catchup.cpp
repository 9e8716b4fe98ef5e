#include "telemill/machine_site/catchup.hpp"

#include <cmath>

#include "telemill/machine_site/slew.hpp"

namespace telemill::machine_site {

void StallCatchUp::reset() noexcept {
  q_ = {};
  qv_ = {};
}

bool StallCatchUp::active() const noexcept {
  for (std::size_t i = 0; i < 3; ++i) {
    if (q_[i] != 0.0 || qv_[i] != 0.0) return true;
  }
  return false;
}

void StallCatchUp::resync(const std::array<double, 3>& target_mm, const std::array<double, 3>& path_rate_mm_s,
                          const DriveFeedback& fb, double dt_s) noexcept {
  for (std::size_t i = 0; i < 3; ++i) {
    const AxisFeedback& a = fb.axis[i];
    if (!std::isfinite(a.generator_mm) || !std::isfinite(a.generator_rate_mm_s)) continue;
    q_[i] = a.generator_mm + a.generator_rate_mm_s * dt_s - target_mm[i];
    qv_[i] = a.generator_rate_mm_s - path_rate_mm_s[i];
  }
}

void StallCatchUp::update(double dt_s) noexcept {
  for (std::size_t i = 0; i < 3; ++i) slew_toward(0.0, ax_[i].speed_mm_s, ax_[i].accel_mm_s2, dt_s, q_[i], qv_[i]);
}

}  // namespace telemill::machine_site
