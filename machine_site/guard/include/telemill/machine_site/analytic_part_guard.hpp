#pragma once
// The part guard of an analytic scene (plane, sphere bump, thin wall), on
// the scene's exact configuration-space obstacle (ConvexCore in
// common/core): a move enters the part when the distance from the tip's
// path to the obstacle's core drops below its inflation radius less the
// tolerance. Exact, so the resolution is the tolerance itself.

#include "telemill/core/analytic_stencil.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/machine_site/part_guard.hpp"

namespace telemill::machine_site {

// The analytic guard evaluates the very function the station's remediation
// keeps its tool outside of, on the same doubles: the tolerance only has to
// absorb the rounding between the station's checks of a move and of its
// braking and the guard's one check of both (about 1e-13 mm at these
// coordinates). 1e-6 mm is far above that and a thousandth of a step.
inline constexpr double kAnalyticGuardTolerance_mm = 1e-6;

class AnalyticPartGuard final : public PartGuard {
 public:
  // Throws std::invalid_argument for what AnalyticStencil refuses (a
  // bull-nose tool, a bad radius) and for a tolerance outside [0, 1) mm.
  explicit AnalyticPartGuard(const AnalyticSceneInfo& info, double tolerance_mm = kAnalyticGuardTolerance_mm);

  GuardVerdict check_move(const MachinePoint& from_M, const MachinePoint& to_M) noexcept override;
  GuardVerdict check_point(const MachinePoint& p_M) noexcept override;
  std::string describe() const override;
  double tolerance_mm() const noexcept override { return tol_mm_; }
  double resolution_mm() const noexcept override { return tol_mm_; }

 private:
  AnalyticSceneInfo info_;
  ConvexCore core_;    // the scene's obstacle
  ConvexCore shrunk_;  // the same with the radius less the tolerance
  double tol_mm_;
};

}  // namespace telemill::machine_site
