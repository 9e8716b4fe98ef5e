#include "telemill/machine_site/path_monitor.hpp"

#include <algorithm>
#include <cmath>

namespace telemill::machine_site {

namespace {
// Rounding of the interpolator, not a tolerance on the contract.
constexpr double kRel = 1e-6;
constexpr double kAbsMm = 1e-9;
}  // namespace

PathMonitor::PathMonitor(const MachineProfile& profile, double stream_period_s, std::shared_ptr<const Stencil> stencil)
    : profile_(profile), period_s_(stream_period_s), stencil_(std::move(stencil)) {
  for (int i = 0; i < 3; ++i) {
    const auto& a = profile_.axis[static_cast<std::size_t>(i)];
    table_tol_mm_[static_cast<std::size_t>(i)] = 1.0 / a.steps_per_mm + a.backlash_mm;
  }
}

void PathMonitor::observe(const MachineCore& core) noexcept {
  ++c_.cycles;
  const MachinePoint& p = core.commanded_p_M();
  const MachineVec& v = core.commanded_v_M();
  const DriveFeedback& fb = core.feedback();
  const MachineState s = core.state();
  const bool moving_state = s == MachineState::running || s == MachineState::hold;

  bool env = false, lim = false;
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const AxisProfile& a = profile_.axis[k];
    if (moving_state) {
      if (p[i] < a.min_mm - kAbsMm || p[i] > a.max_mm + kAbsMm) env = true;
      const double tbl = fb.axis[k].table_mm;
      if (tbl < a.min_mm - table_tol_mm_[k] || tbl > a.max_mm + table_tol_mm_[k]) env = true;
    }
    // E-stop and faults stop the path at once on purpose: only motion the
    // machine plans (running, holding) is held to the limits.
    if (!moving_state) continue;
    const double speed_ratio = std::abs(v[i]) / a.max_speed_mm_s;
    c_.max_speed_ratio = std::max(c_.max_speed_ratio, speed_ratio);
    if (speed_ratio > 1.0 + kRel) lim = true;
    if (have_prev_) {
      const double dv_allowed = a.max_accel_mm_s2 * period_s_;
      const double accel_ratio = std::abs(v[i] - prev_v_M_[i]) / dv_allowed;
      c_.max_accel_ratio = std::max(c_.max_accel_ratio, accel_ratio);
      if (accel_ratio > 1.0 + kRel) lim = true;
    }
  }
  if (env) ++c_.envelope_violations;
  if (lim) ++c_.limit_violations;
  if (stencil_ && moving_state && stencil_->collides(p)) ++c_.stencil_violations;
  prev_v_M_ = v;
  have_prev_ = moving_state;
}

}  // namespace telemill::machine_site
