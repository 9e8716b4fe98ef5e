#pragma once
// An independent watch on what the machine actually does, run after every
// servo cycle: it does not trust the validator it is checking. It counts
//   - envelope violations: commanded path or table outside the envelope
//     (the table with a tolerance of one step plus backlash);
//   - limit violations: path speed above v_max on an axis, or a change of
//     path velocity within one cycle larger than a_max times the stream
//     period (the proxy contract's |Δ²p| <= a_max T² seen at servo rate);
//   - stencil violations: the commanded path inside the stencil, when the
//     machine site was given the part (defense in depth).
// Allocation-free, lock-free; read the counts after the servo thread stops.

#include <array>
#include <cstdint>
#include <memory>

#include "telemill/core/profile.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/machine_site/machine_core.hpp"

namespace telemill::machine_site {

struct MonitorCounts {
  std::uint64_t cycles{0};
  std::uint64_t envelope_violations{0};
  std::uint64_t limit_violations{0};
  std::uint64_t stencil_violations{0};
  double max_speed_ratio{0.0};  // largest |v_i| / v_max_i seen
  double max_accel_ratio{0.0};  // largest |Δv_i| / (a_max_i T) seen
};

class PathMonitor {
 public:
  // stream_period_s: the setpoint period the operator plans at (the
  // profile's update period unless configured otherwise).
  PathMonitor(const MachineProfile& profile, double stream_period_s, std::shared_ptr<const Stencil> stencil);

  // After each servo cycle of `core`.
  void observe(const MachineCore& core) noexcept;
  const MonitorCounts& counts() const noexcept { return c_; }

 private:
  MachineProfile profile_;
  double period_s_;
  std::shared_ptr<const Stencil> stencil_;
  std::array<double, 3> table_tol_mm_{};
  bool have_prev_{false};
  MachineVec prev_v_M_{};
  MonitorCounts c_{};
};

}  // namespace telemill::machine_site
