#pragma once
// The analysis step (thesis §3.3.2, §5.6-5.8): move the virtual tool toward
// the target by speed-limit, decollide, speed-limit, keeping every produced
// setpoint sequence inside the envelope, outside the stencil (swept moves
// included) and within |Δp| <= v_max T and |Δ²p| <= a_max T² per axis.
//
// Validated once at construction (throws std::invalid_argument); step() is
// noexcept, allocation-free, and on any non-ok status leaves `vt` unchanged.

#include <memory>

#include "telemill/core/profile.hpp"
#include "telemill/core/status.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/core/virtual_tool.hpp"

namespace telemill {

class VirtualToolModel {
 public:
  VirtualToolModel(const MachineProfile& profile, std::shared_ptr<const Stencil> stencil, ContactModel contact);

  // One analysis period: target_M is the haptic point mapped to machine space.
  Status step(const MachinePoint& target_M, double period_s, VirtualTool& vt) const noexcept;

  // Whether vt is a state step() can start from: finite, inside the
  // envelope, outside the stencil, its last step within v_max T, and its
  // braking path (see docs/core.md) free. A tool at rest at a free point
  // inside the envelope always is. Returns ok or the reason it is not.
  Status check_state(const VirtualTool& vt, double period_s) const noexcept;

  const MachineProfile& profile() const { return profile_; }
  const Stencil& stencil() const { return *stencil_; }
  ContactModel contact() const { return contact_; }

 private:
  MachineProfile profile_;
  std::shared_ptr<const Stencil> stencil_;
  ContactModel contact_;
  double guard_tolerance_mm_{0.0};  // braking guard: bracket width at which bisection stops
};

}  // namespace telemill
