#include "telemill/operator_station/sim_operator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace telemill {
namespace {

void require_positive(double v, const char* key) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw std::invalid_argument(std::string("simulated operator: ") + key + " must be finite and > 0, got " +
                                std::to_string(v));
  }
}
void require_non_negative(double v, const char* key) {
  if (!std::isfinite(v) || v < 0.0) {
    throw std::invalid_argument(std::string("simulated operator: ") + key + " must be finite and >= 0, got " +
                                std::to_string(v));
  }
}

}  // namespace

SimulatedOperatorDevice::SimulatedOperatorDevice(const Clock& clock, const DeviceProfile& device,
                                                 HandTrajectory hand_path, HandParams hand, DeviceDynamicsParams dyn,
                                                 DeviceTiming timing)
    : HapticDevice(clock, device.max_force_n, timing),
      profile_(device),
      path_(std::move(hand_path)),
      hand_(hand),
      dyn_(dyn) {
  require_positive(hand.stiffness_n_per_m, "hand.stiffness_n_per_m");
  require_non_negative(hand.damping_n_s_per_m, "hand.damping_n_s_per_m");
  require_positive(hand.max_force_n, "hand.max_force_n");
  require_positive(dyn.mass_kg, "device.mass_kg");
  require_non_negative(dyn.coulomb_friction_n, "device.coulomb_friction_n");
  require_positive(dyn.coulomb_v_eps_mm_s, "device.coulomb_v_eps_mm_s");
  require_non_negative(dyn.viscous_n_s_per_m, "device.viscous_n_s_per_m");
  require_positive(dyn.substep_s, "device.substep_s");
  require_non_negative(dyn.position_resolution_mm, "device.position_resolution_mm");
  require_non_negative(hand.tremor_amplitude_mm, "hand.tremor_amplitude_mm");
  require_positive(hand.tremor_hz, "hand.tremor_hz");
  if (path_.knots().empty()) throw std::invalid_argument("simulated operator: empty hand path");
  x_m_ = path_.knots().front().p_H.v * 1e-3;
}

std::string SimulatedOperatorDevice::describe() const {
  std::ostringstream os;
  os << "simulated operator on " << profile_.name << " (hand k=" << hand_.stiffness_n_per_m
     << " N/m b=" << hand_.damping_n_s_per_m << " N s/m; device m=" << dyn_.mass_kg << " kg, friction "
     << dyn_.coulomb_friction_n << " N)";
  return os.str();
}

void SimulatedOperatorDevice::integrate_to(double t_s) noexcept {
  const Eigen::Vector3d half_ws_m = profile_.workspace_mm * 0.5e-3;
  const bool stops = dyn_.hard_stops && (half_ws_m.array() > 0.0).all();
  const Eigen::Vector3d gravity_n(0.0, 0.0, -profile_.grip_weight_n);
  const double v_eps_m_s = dyn_.coulomb_v_eps_mm_s * 1e-3;
  while (script_t_s_ < t_s) {
    const double dt = std::min(dyn_.substep_s, t_s - script_t_s_);
    HapticPoint target_H;
    HapticVec target_v_H;
    path_.sample(script_t_s_, target_H, target_v_H);
    if (hand_.tremor_amplitude_mm > 0.0) {
      // Tremor: two components (f and 2.37 f) on every axis, phase-shifted per axis.
      const double w = 2.0 * std::numbers::pi * hand_.tremor_hz;
      for (int i = 0; i < 3; ++i) {
        const double ph = 1.7 * i;
        const double a = hand_.tremor_amplitude_mm;
        target_H.v[i] += a * (std::sin(w * script_t_s_ + ph) + 0.4 * std::sin(2.37 * w * script_t_s_ + 2.0 * ph));
        target_v_H.v[i] +=
            a * w * (std::cos(w * script_t_s_ + ph) + 0.4 * 2.37 * std::cos(2.37 * w * script_t_s_ + 2.0 * ph));
      }
    }
    // Hand: spring-damper toward the scripted target, saturating.
    Eigen::Vector3d f_hand =
        hand_.stiffness_n_per_m * (target_H.v * 1e-3 - x_m_) + hand_.damping_n_s_per_m * (target_v_H.v * 1e-3 - v_m_s_);
    const double hand_mag = f_hand.norm();
    if (hand_mag > hand_.max_force_n) f_hand *= hand_.max_force_n / hand_mag;
    // Friction: Coulomb, regularized below v_eps so it is continuous, plus viscous.
    const double speed = v_m_s_.norm();
    const Eigen::Vector3d f_fric =
        -dyn_.coulomb_friction_n * v_m_s_ / std::max(speed, v_eps_m_s) - dyn_.viscous_n_s_per_m * v_m_s_;
    const Eigen::Vector3d f_net = f_motor_n_ + f_hand + f_fric + gravity_n;
    const Eigen::Vector3d v_new = v_m_s_ + f_net * (dt / dyn_.mass_kg);
    Eigen::Vector3d x_new = x_m_ + v_new * dt;
    Eigen::Vector3d v_out = v_new;
    const Eigen::Vector3d dx = x_new - x_m_;
    audit_.hand_work_j += f_hand.dot(dx);
    audit_.motor_work_j += f_motor_n_.dot(dx);
    audit_.friction_loss_j -= f_fric.dot(dx);
    if (stops) {
      for (int i = 0; i < 3; ++i) {
        if (x_new[i] > half_ws_m[i] || x_new[i] < -half_ws_m[i]) {
          x_new[i] = std::clamp(x_new[i], -half_ws_m[i], half_ws_m[i]);
          audit_.friction_loss_j += 0.5 * dyn_.mass_kg * v_out[i] * v_out[i];  // inelastic stop
          v_out[i] = 0.0;
        }
      }
    }
    x_m_ = x_new;
    v_m_s_ = v_out;
    script_t_s_ += dt;
  }
  audit_.kinetic_j = 0.5 * dyn_.mass_kg * v_m_s_.squaredNorm();
}

Status SimulatedOperatorDevice::backend_read(MonoTime now, DeviceSample& out) noexcept {
  if (!started_) {
    started_ = true;
    t0_ = now;
  }
  integrate_to(to_seconds(now - t0_));
  Eigen::Vector3d p_mm = x_m_ * 1e3;
  if (dyn_.position_resolution_mm > 0.0) {
    const double q = dyn_.position_resolution_mm;
    for (int i = 0; i < 3; ++i) p_mm[i] = std::round(p_mm[i] / q) * q;  // encoder counts
  }
  out.p_H = HapticPoint(p_mm);
  out.v_H = HapticVec(Eigen::Vector3d(v_m_s_ * 1e3));
  out.t = now;
  out.button = false;
  return Status::ok;
}

Status SimulatedOperatorDevice::backend_write(const HapticForce& f_H, MonoTime) noexcept {
  f_motor_n_ = f_H.v;  // already clipped to the device limit by HapticDevice::write
  return Status::ok;
}

}  // namespace telemill
