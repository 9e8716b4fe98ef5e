#pragma once
// Speed and acceleration limiting of the virtual tool (thesis §5.8, extended
// with acceleration). Pure functions on per-period displacements: a "step" is
// the displacement of one period T, so the per-axis velocity limit reads
// |s_i| <= v_i T and the acceleration limit |s_i - s_prev_i| <= a_i T².
//
// All functions are noexcept and allocation-free (they run in the analysis
// loop and, for brake_step, in the machine site's hold logic).

#include <Eigen/Core>
#include <cstdint>

namespace telemill {

// Per-period bounds of one axis set, derived once per period length.
struct StepLimits {
  Eigen::Vector3d max_step_mm{Eigen::Vector3d::Zero()};   // v_max,i * T
  Eigen::Vector3d max_dstep_mm{Eigen::Vector3d::Zero()};  // a_max,i * T²
};

// Rounding margin: limits are shrunk by this relative amount inside the
// limiter so that products like u_i * (v_i T / |u_i|) never exceed v_i T by
// an ulp. Checkers should accept a relative excess up to kLimitCheckRelTol.
inline constexpr double kLimitShrink = 1e-12;
inline constexpr double kLimitCheckRelTol = 1e-9;

// Builds the per-period bounds (shrunk by kLimitShrink) from per-axis speed
// (mm/s) and acceleration (mm/s²) limits. period_s must be finite and > 0.
StepLimits make_step_limits(const Eigen::Vector3d& max_speed_mm_s, const Eigen::Vector3d& max_accel_mm_s2,
                            double period_s) noexcept;

// Largest scalar length along the unit vector u that respects the per-axis
// bounds `per_axis` (min over axes of per_axis_i / |u_i|).
double along_limit(const Eigen::Vector3d& u, const Eigen::Vector3d& per_axis) noexcept;

// The thesis's velocity limit: when the largest per-axis ratio |d_i| / max_i
// exceeds one, the whole displacement is divided by it, so the direction is
// kept. Sets *limited when it scaled.
Eigen::Vector3d limit_speed(const Eigen::Vector3d& d, const Eigen::Vector3d& max_step_mm,
                            bool* limited = nullptr) noexcept;

// The direction-preserving brake: the next step is s_prev scaled down by the
// largest factor the per-axis acceleration bounds allow (to zero if they
// allow it). Its length shrinks by min(|s|, along_limit(s/|s|, max_dstep))
// each period, so repeated braking stops on a straight segment.
Eigen::Vector3d brake_step(const Eigen::Vector3d& s_prev, const Eigen::Vector3d& max_dstep_mm) noexcept;

// Length still travelled by repeated brake_step after a step of length
// step_mm, when each brake shortens the step by dstep_mm (the along-direction
// acceleration bound): sum over k >= 1 of max(0, step - k*dstep).
double braking_distance_mm(double step_mm, double dstep_mm) noexcept;

// Largest step length sigma such that sigma + braking_distance_mm(sigma) <= D:
// taking it leaves enough room to brake to zero before the goal.
double max_stopping_step_mm(double distance_mm, double dstep_mm) noexcept;

struct LimitedStep {
  Eigen::Vector3d step{Eigen::Vector3d::Zero()};
  std::uint32_t flags{0};  // LimiterFlag bits (kSpeedLimited, kAccelLimited)
};

// The full limiter: the step from the current position toward a goal at
// displacement to_goal, given the previous step. remaining_mm (>= |to_goal|)
// is the path length still to go, used to cap the speed so the tool can
// brake to zero before it. The result satisfies both per-axis bounds; it is
// along to_goal whenever that is compatible with the acceleration bound, and
// otherwise the velocity change (not each axis) is scaled.
LimitedStep limit_step(const Eigen::Vector3d& s_prev, const Eigen::Vector3d& to_goal, double remaining_mm,
                       const StepLimits& lim) noexcept;

}  // namespace telemill
