#pragma once
// The coupling force (thesis §5.4) between the grip and the virtual tool, in
// haptic space: a stiff spring plus damping on the relative velocity (the
// thesis had none) plus buoyancy for the grip's weight, saturated at the
// device's force limit. Gains are checked against the device profile once.

#include "telemill/core/frames.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/status.hpp"

namespace telemill {

struct CouplingGains {
  double stiffness_n_per_mm{0.0};
  double damping_n_s_per_mm{0.0};
  double force_limit_n{0.0};
  HapticForce buoyancy_H{};  // constant upward force cancelling the grip's weight
};

// Builds gains from a device profile (defaults from the profile where an
// argument is negative) and checks them; throws std::invalid_argument naming
// the gain and the device limit it breaks. The device's stable stiffness is
// taken as given for a 1 ms haptic period and scaled down by 1 ms / period
// for slower loops (see docs/core.md, "Coupling").
CouplingGains make_coupling_gains(const DeviceProfile& device, double stiffness_n_per_m = -1.0,
                                  double damping_n_s_per_m = -1.0, double haptic_period_s = 1e-3);

struct CouplingOutput {
  HapticForce f_H{};
  bool saturated{false};
};

// f_H = K (p_tool_H - p_grip_H) + C (v_tool_H - v_grip_H) + buoyancy, clipped
// to force_limit_n in magnitude (direction kept). Non-finite input gives
// non_finite_input and a zero force.
Status coupling_force(const CouplingGains& g, const HapticPoint& p_grip_H, const HapticVec& v_grip_H,
                      const HapticPoint& p_tool_H, const HapticVec& v_tool_H, CouplingOutput& out) noexcept;

}  // namespace telemill
