// The analysis step: speed-limit, decollide, speed-limit (thesis §3.3.2),
// then the braking guard that makes an acceleration-limited tool safe.
//
// Invariant kept between steps (docs/core.md, "Braking invariant"): from the
// current state, repeated direction-preserving braking (brake_step) stops on
// a straight segment that is inside the envelope and outside the stencil. A
// candidate step is accepted only if the straight move it makes plus its own
// braking segment are free; otherwise it is pulled toward the brake-only
// step, which is free by the invariant.

#include "telemill/core/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "telemill/core/speed_limit.hpp"

namespace telemill {

namespace {

// Bisection steps between the brake-only step and a rejected candidate, at
// most; it stops sooner once the bracket is shorter than a sixteenth of the
// machine's finest step (a step found closer than that moves no motor).
constexpr int kGuardBisections = 12;
constexpr double kGuardStepFraction = 1.0 / 16.0;
// Longest period accepted: beyond it the speed/acceleration model of one
// straight move per period stops meaning anything for a real machine.
constexpr double kMaxPeriod_s = 10.0;
// Target and accepted braking ends stay this far inside the envelope, so the
// rounding of later brake steps can never leave it.
constexpr double kEnvelopeInset_mm = 1e-9;

void check_profile(const MachineProfile& p) {
  const char* axes = "xyz";
  for (std::size_t i = 0; i < 3; ++i) {
    const AxisProfile& a = p.axis[i];
    const std::string key = std::string("axis.") + axes[i];
    auto bad = [&](const char* what) {
      throw std::invalid_argument("machine profile '" + p.name + "': " + key + "." + what);
    };
    if (!(std::isfinite(a.min_mm) && std::isfinite(a.max_mm) && a.min_mm < a.max_mm)) {
      bad("min_mm/max_mm must be finite with min_mm < max_mm");
    }
    if (!(std::isfinite(a.max_speed_mm_s) && a.max_speed_mm_s > 0.0)) bad("max_speed_mm_s must be finite and > 0");
    if (!(std::isfinite(a.max_accel_mm_s2) && a.max_accel_mm_s2 > 0.0)) {
      bad("max_accel_mm_s2 must be finite and > 0");
    }
  }
}

}  // namespace

VirtualToolModel::VirtualToolModel(const MachineProfile& profile, std::shared_ptr<const Stencil> stencil,
                                   ContactModel contact)
    : profile_(profile), stencil_(std::move(stencil)), contact_(contact) {
  check_profile(profile_);
  double finest_steps_per_mm = 0.0;
  for (const AxisProfile& a : profile_.axis) finest_steps_per_mm = std::max(finest_steps_per_mm, a.steps_per_mm);
  guard_tolerance_mm_ = finest_steps_per_mm > 0.0 ? kGuardStepFraction / finest_steps_per_mm : 0.0;
  if (!stencil_) throw std::invalid_argument("VirtualToolModel: the stencil must not be null");
  if (contact_ != ContactModel::sticking && contact_ != ContactModel::sliding) {
    throw std::invalid_argument("VirtualToolModel: unknown contact model");
  }
}

namespace {

struct Box {
  Eigen::Vector3d lo;
  Eigen::Vector3d hi;
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
};

// A candidate step s from p is safe when the straight move p -> p+s and the
// braking segment after it (collinear, so one straight move p -> end) are
// inside the envelope and outside the stencil.
bool step_is_safe(const Stencil& st, const Box& env, const StepLimits& lim, const Eigen::Vector3d& p,
                  const Eigen::Vector3d& s) {
  const double len = s.norm();
  if (len == 0.0) return true;  // staying put is free by the invariant
  const Eigen::Vector3d u = s / len;
  const double brake = braking_distance_mm(len, along_limit(u, lim.max_dstep_mm));
  const Eigen::Vector3d q = p + s;
  const Eigen::Vector3d end = q + u * brake;
  if (!env.contains(q) || !env.contains(end)) return false;
  return !st.sweep_collides(MachinePoint(p), MachinePoint(end));
}

}  // namespace

Status VirtualToolModel::check_state(const VirtualTool& vt, double period_s) const noexcept {
  if (!std::isfinite(period_s) || period_s <= 0.0 || period_s > kMaxPeriod_s) return Status::bad_period;
  if (!vt.p_M.all_finite() || !vt.step_M.all_finite()) return Status::non_finite_input;
  if (!profile_.inside_envelope(vt.p_M)) return Status::outside_envelope;
  if (stencil_->collides(vt.p_M)) return Status::infeasible;
  const StepLimits lim = make_step_limits(profile_.max_speed_mm_s(), profile_.max_accel_mm_s2(), period_s);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(vt.step_M[i]) > lim.max_step_mm[i] * (1.0 + kLimitCheckRelTol)) return Status::infeasible;
  }
  // The braking path from here: the next brake step and everything after it.
  const Eigen::Vector3d sb = brake_step(vt.step_M.v, lim.max_dstep_mm);
  const Box env{profile_.envelope_min_M().v, profile_.envelope_max_M().v};
  if (!step_is_safe(*stencil_, env, lim, vt.p_M.v, sb)) return Status::infeasible;
  return Status::ok;
}

Status VirtualToolModel::step(const MachinePoint& target_M, double period_s, VirtualTool& vt) const noexcept {
  if (!std::isfinite(period_s) || period_s <= 0.0 || period_s > kMaxPeriod_s) return Status::bad_period;
  if (!target_M.all_finite() || !vt.p_M.all_finite() || !vt.step_M.all_finite()) {
    return Status::non_finite_input;
  }
  const StepLimits lim = make_step_limits(profile_.max_speed_mm_s(), profile_.max_accel_mm_s2(), period_s);
  const Eigen::Vector3d p = vt.p_M.v;
  const Eigen::Vector3d s_prev = vt.step_M.v;
  // A previous step over the speed bound means the state did not come from
  // this model at this period: refuse rather than guess.
  for (int i = 0; i < 3; ++i) {
    if (std::abs(s_prev[i]) > lim.max_step_mm[i] * (1.0 + kLimitCheckRelTol)) return Status::infeasible;
  }

  std::uint32_t flags = 0;
  const Box env{profile_.envelope_min_M().v.array() + kEnvelopeInset_mm,
                profile_.envelope_max_M().v.array() - kEnvelopeInset_mm};
  const Eigen::Vector3d target = target_M.v.cwiseMax(env.lo).cwiseMin(env.hi);
  if (target != target_M.v) flags |= kEnvelopeLimited;

  // 1. Speed limit: a candidate within one step of the tool keeps the
  //    collision search local (and a thin wall in front of the tool).
  bool scaled = false;
  const Eigen::Vector3d c1 = p + limit_speed(target - p, lim.max_step_mm, &scaled);
  if (scaled) flags |= kSpeedLimited;

  // 2. Decollide, with the previous virtual tool as history.
  Eigen::Vector3d goal = c1;
  if (contact_ == ContactModel::sticking) {
    if (stencil_->collides(MachinePoint(c1)) || stencil_->sweep_collides(MachinePoint(p), MachinePoint(c1))) {
      goal = p;
    }
  } else {
    MachinePoint g;
    if (stencil_->nearest_free(MachinePoint(p), MachinePoint(c1), g) == Status::ok) {
      goal = g.v;
    } else {
      goal = p;
    }
  }
  if (goal != c1) flags |= kCollision;
  const Eigen::Vector3d clamped = goal.cwiseMax(env.lo).cwiseMin(env.hi);
  if (clamped != goal) {
    flags |= kEnvelopeLimited;
    goal = clamped;
  }

  // 3. Speed and acceleration limit toward the decollided goal. The braking
  //    cap uses the whole remaining path (this step plus what the first
  //    limiter cut off), not just one step, or the tool could never speed up.
  const double remaining = (goal - p).norm() + (target - c1).norm();
  const LimitedStep ls = limit_step(s_prev, goal - p, remaining, lim);
  flags |= ls.flags;

  // 4. Braking guard.
  Eigen::Vector3d s = ls.step;
  if (!step_is_safe(*stencil_, env, lim, p, s)) {
    flags |= kBraking;
    const Eigen::Vector3d sb = brake_step(s_prev, lim.max_dstep_mm);
    const Eigen::Vector3d ds = s - sb;
    double lo = 0.0;
    double hi = 1.0;
    const double ds_mm = ds.norm();
    for (int it = 0; it < kGuardBisections && (hi - lo) * ds_mm > guard_tolerance_mm_; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (step_is_safe(*stencil_, env, lim, p, sb + ds * mid)) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    s = sb + ds * lo;
  }

  vt.p_M = MachinePoint(Eigen::Vector3d(p + s));
  vt.step_M = MachineVec(s);
  vt.flags = flags;
  return Status::ok;
}

}  // namespace telemill
