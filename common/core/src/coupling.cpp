#include "telemill/core/coupling.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace telemill {

namespace {
constexpr double kReferenceHapticPeriod_s = 1e-3;
std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

CouplingGains make_coupling_gains(const DeviceProfile& device, double stiffness_n_per_m, double damping_n_s_per_m,
                                  double haptic_period_s) {
  const std::string who = "coupling for device '" + device.name + "': ";
  if (!std::isfinite(haptic_period_s) || haptic_period_s <= 0.0 || haptic_period_s > 0.1) {
    throw std::invalid_argument(who + "haptic_period_s must be in (0, 0.1] s, got " + num(haptic_period_s));
  }
  if (!(std::isfinite(device.max_force_n) && device.max_force_n > 0.0)) {
    throw std::invalid_argument(who + "device max_force_n must be finite and > 0, got " + num(device.max_force_n));
  }
  if (!(std::isfinite(device.max_stiffness_n_per_m) && device.max_stiffness_n_per_m > 0.0) ||
      !(std::isfinite(device.max_damping_n_s_per_m) && device.max_damping_n_s_per_m >= 0.0) ||
      !(std::isfinite(device.grip_weight_n) && device.grip_weight_n >= 0.0)) {
    throw std::invalid_argument(who + "device stiffness/damping/grip weight must be finite and non-negative");
  }
  // A negative argument means "use the device's own stable limit". NaN is not
  // negative and is caught by the finiteness checks below.
  const double k = stiffness_n_per_m < 0.0
                       ? device.max_stiffness_n_per_m * std::min(1.0, kReferenceHapticPeriod_s / haptic_period_s)
                       : stiffness_n_per_m;
  const double c = damping_n_s_per_m < 0.0 ? device.max_damping_n_s_per_m : damping_n_s_per_m;
  if (!std::isfinite(k) || k <= 0.0) {
    throw std::invalid_argument(who + "stiffness_n_per_m must be finite and > 0, got " + num(k));
  }
  // Device tables give the stable stiffness at the usual 1 kHz haptic rate.
  // The sampled spring's energy leak grows with K T (Colgate's passivity
  // bound b > K T / 2 + |B|), so a slower loop gets a proportionally lower
  // ceiling.
  const double k_limit = device.max_stiffness_n_per_m * std::min(1.0, kReferenceHapticPeriod_s / haptic_period_s);
  if (k > k_limit) {
    throw std::invalid_argument(who + "stiffness_n_per_m = " + num(k) + " exceeds the device's stable stiffness " +
                                num(k_limit) + " N/m at a haptic period of " + num(haptic_period_s) + " s");
  }
  if (!std::isfinite(c) || c < 0.0) {
    throw std::invalid_argument(who + "damping_n_s_per_m must be finite and >= 0, got " + num(c));
  }
  if (c > device.max_damping_n_s_per_m) {
    throw std::invalid_argument(who + "damping_n_s_per_m = " + num(c) + " exceeds the device's stable damping " +
                                num(device.max_damping_n_s_per_m) + " N s/m");
  }
  CouplingGains g;
  // Haptic space is in millimetres: N/m -> N/mm, N s/m -> N s/mm.
  g.stiffness_n_per_mm = k * 1e-3;
  g.damping_n_s_per_mm = c * 1e-3;
  g.force_limit_n = device.max_force_n;
  g.buoyancy_H = HapticForce(0.0, 0.0, device.grip_weight_n);
  return g;
}

Status coupling_force(const CouplingGains& g, const HapticPoint& p_grip_H, const HapticVec& v_grip_H,
                      const HapticPoint& p_tool_H, const HapticVec& v_tool_H, CouplingOutput& out) noexcept {
  if (!p_grip_H.all_finite() || !v_grip_H.all_finite() || !p_tool_H.all_finite() || !v_tool_H.all_finite()) {
    out.f_H = HapticForce{};
    out.saturated = false;
    return Status::non_finite_input;
  }
  // The spring pulls the grip toward the virtual tool; damping acts on the
  // relative velocity; buoyancy carries the grip's weight.
  const Eigen::Vector3d f = g.stiffness_n_per_mm * (p_tool_H.v - p_grip_H.v) +
                            g.damping_n_s_per_mm * (v_tool_H.v - v_grip_H.v) + g.buoyancy_H.v;
  const double mag = f.norm();
  if (!std::isfinite(mag)) {
    // Finite inputs so large that the force overflows: no direction to keep.
    out.f_H = HapticForce{};
    out.saturated = false;
    return Status::non_finite_input;
  }
  if (mag > g.force_limit_n) {
    out.f_H = HapticForce(Eigen::Vector3d(f * (g.force_limit_n / mag)));
    out.saturated = true;
  } else {
    out.f_H = HapticForce(f);
    out.saturated = false;
  }
  return Status::ok;
}

}  // namespace telemill
