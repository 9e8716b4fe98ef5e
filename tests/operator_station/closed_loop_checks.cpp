#include "closed_loop_checks.hpp"

#include <cmath>
#include <sstream>

namespace telemill::test {

void ContractObserver::fail(std::size_t i, const std::string& what) {
  ++count_;
  if (violation_.empty()) violation_ = "setpoint " + std::to_string(i) + ": " + what;
}

void ContractObserver::send_setpoint(const Setpoint& sp) noexcept {
  const std::size_t i = sps_.size();
  sps_.push_back(sp);
  if (machine_ == nullptr) return;
  const MachinePoint& p = sp.p_M;
  if (!machine_->inside_envelope(p, 1e-9)) fail(i, "outside the envelope");
  if (stencil_->collides(p)) fail(i, "inside the stencil");
  if (i == 0 || sps_[i - 1].session_id != sp.session_id) return;
  const Setpoint& a = sps_[i - 1];
  const double T = static_cast<double>(sp.period_ns) * 1e-9;
  if (stencil_->sweep_collides(a.p_M, p)) fail(i, "swept move crosses the stencil");
  const Eigen::Vector3d v = machine_->max_speed_mm_s();
  const Eigen::Vector3d acc = machine_->max_accel_mm_s2();
  for (int k = 0; k < 3; ++k) {
    const double d = p[k] - a.p_M[k];
    if (std::abs(d) > v[k] * T * (1.0 + 1e-9) + 1e-12) {
      std::ostringstream os;
      os << "axis " << k << " step " << d << " mm > v_max T = " << v[k] * T;
      fail(i, os.str());
    }
    if (i >= 2 && sps_[i - 2].session_id == sp.session_id) {
      const double dd = p[k] - 2.0 * a.p_M[k] + sps_[i - 2].p_M[k];
      if (std::abs(dd) > acc[k] * T * T * (1.0 + 1e-6) + 1e-12) {
        std::ostringstream os;
        os << "axis " << k << " second difference " << dd << " mm > a_max T^2 = " << acc[k] * T * T;
        fail(i, os.str());
      }
    }
  }
}

Xyz tool_in_haptic(const ToolSnapshot& t) {
  return xyz((vec(t.p_M) - vec(t.offset_M)) * t.scale);
}

double EnergyProbe::spring_j(const Xyz& grip_H, const Xyz& tool_H) const {
  // The coupling force is clip(K (tool - grip) + buoyancy): a radial field
  // around the anchor shifted by buoyancy / K, so its potential is that of
  // the saturated spring about the shifted anchor.
  const CouplingGains& g = run_->app->gains();
  const Eigen::Vector3d anchor = vec(tool_H) + g.buoyancy_H.v / g.stiffness_n_per_mm;
  const double d_mm = (vec(grip_H) - anchor).norm();
  const double d_sat = g.force_limit_n / g.stiffness_n_per_mm;
  const double u_nmm =
      d_mm <= d_sat ? 0.5 * g.stiffness_n_per_mm * d_mm * d_mm : g.force_limit_n * (d_mm - 0.5 * d_sat);
  return u_nmm * 1e-3;  // N mm -> J
}

void EnergyProbe::sample() {
  const GripSnapshot g = run_->app->grip_snapshot();
  const ToolSnapshot t = run_->app->tool_snapshot();
  const Xyz tool_H = tool_in_haptic(t);
  const EnergyAudit& a = run_->sim->audit();
  hand_work_j_ = a.hand_work_j;
  if (!first_) {
    // Work by the anchor: the spring's change when the tool moved under a fixed grip.
    w_tool_j_ += spring_j(g.p_H, tool_H) - spring_j(g.p_H, last_tool_H_);
  }
  // Kinetic + coupling + the grip's weight (the simulated device has it;
  // buoyancy cancels it only while the coupling is not saturated).
  const double e = a.kinetic_j + spring_j(g.p_H, tool_H) + run_->device.grip_weight_n * g.p_H[2] * 1e-3;
  if (first_) {
    e0_ = e;
    first_ = false;
  }
  last_tool_H_ = tool_H;
  max_energy_j_ = std::max(max_energy_j_, e);
  max_excess_j_ = std::max(max_excess_j_, e - e0_ - a.hand_work_j - w_tool_j_);
  ++n_;
}

void EnergyProbe::attach(StationRun& run) {
  run_ = &run;
  run.app->scheduler().add("energy-probe", 1000.0, run.app->clock().now(), [this](MonoTime) { sample(); });
}

}  // namespace telemill::test
