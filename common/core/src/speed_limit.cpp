#include "telemill/core/speed_limit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "telemill/core/virtual_tool.hpp"

namespace telemill {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

StepLimits make_step_limits(const Eigen::Vector3d& max_speed_mm_s, const Eigen::Vector3d& max_accel_mm_s2,
                            double period_s) noexcept {
  StepLimits l;
  const double shrink = 1.0 - kLimitShrink;
  l.max_step_mm = max_speed_mm_s * (period_s * shrink);
  l.max_dstep_mm = max_accel_mm_s2 * (period_s * period_s * shrink);
  return l;
}

double along_limit(const Eigen::Vector3d& u, const Eigen::Vector3d& per_axis) noexcept {
  double best = kInf;
  for (int i = 0; i < 3; ++i) {
    const double a = std::abs(u[i]);
    if (a > 0.0) best = std::min(best, per_axis[i] / a);
  }
  return best;
}

Eigen::Vector3d limit_speed(const Eigen::Vector3d& d, const Eigen::Vector3d& max_step_mm, bool* limited) noexcept {
  double ratio = 0.0;
  for (int i = 0; i < 3; ++i) ratio = std::max(ratio, std::abs(d[i]) / max_step_mm[i]);
  if (ratio > 1.0) {
    if (limited != nullptr) *limited = true;
    return d / ratio;
  }
  if (limited != nullptr) *limited = false;
  return d;
}

Eigen::Vector3d brake_step(const Eigen::Vector3d& s_prev, const Eigen::Vector3d& max_dstep_mm) noexcept {
  // mu is the fraction of the step that may be removed this period; it is
  // the same for every axis, so the direction of travel is kept.
  double mu = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double a = std::abs(s_prev[i]);
    if (a > 0.0) mu = std::min(mu, max_dstep_mm[i] / a);
  }
  if (mu >= 1.0) return Eigen::Vector3d::Zero();
  return s_prev * (1.0 - mu);
}

double braking_distance_mm(double step_mm, double dstep_mm) noexcept {
  if (!(step_mm > 0.0)) return 0.0;
  if (!(dstep_mm > 0.0)) return kInf;
  const double n = std::floor(step_mm / dstep_mm);
  return n * step_mm - dstep_mm * n * (n + 1.0) * 0.5;
}

double max_stopping_step_mm(double distance_mm, double dstep_mm) noexcept {
  if (!(distance_mm > 0.0)) return 0.0;
  if (!(dstep_mm > 0.0)) return 0.0;
  // F(sigma) = sigma + braking_distance(sigma) is increasing and piecewise
  // linear; on [n d, (n+1) d) it is (n+1) sigma - d n (n+1) / 2, and
  // F(n d) = d n (n+1) / 2. Find the piece holding D, then solve it.
  const double x = distance_mm / dstep_mm;
  double n = std::floor((std::sqrt(1.0 + 8.0 * x) - 1.0) * 0.5);
  while (n > 0.0 && n * (n + 1.0) * 0.5 > x) n -= 1.0;
  while ((n + 1.0) * (n + 2.0) * 0.5 <= x) n += 1.0;
  const double sigma = distance_mm / (n + 1.0) + dstep_mm * n * 0.5;
  return std::min(sigma, distance_mm);
}

LimitedStep limit_step(const Eigen::Vector3d& s_prev, const Eigen::Vector3d& to_goal, double remaining_mm,
                       const StepLimits& lim) noexcept {
  LimitedStep out;
  const double len = to_goal.norm();
  Eigen::Vector3d desired = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  double sigma_v = kInf;
  if (len > 0.0) {
    u = to_goal / len;
    sigma_v = along_limit(u, lim.max_step_mm);
    const double dstep_u = along_limit(u, lim.max_dstep_mm);
    const double sigma_stop = max_stopping_step_mm(std::max(remaining_mm, len), dstep_u);
    double sigma = std::min(len, std::min(sigma_v, sigma_stop));
    if (sigma_v < len && sigma_v <= sigma_stop) out.flags |= kSpeedLimited;
    if (sigma_stop < len && sigma_stop < sigma_v) out.flags |= kAccelLimited;
    sigma = std::max(sigma, 0.0);

    // Keep the direction of travel when the acceleration bound allows it:
    // the lengths sigma' with |sigma' u_i - s_prev_i| <= dstep_i for every
    // axis form an interval [lo, hi].
    double lo = 0.0;
    double hi = sigma_v;
    for (int i = 0; i < 3; ++i) {
      const double ui = u[i];
      const double di = lim.max_dstep_mm[i];
      if (ui == 0.0) {
        if (std::abs(s_prev[i]) > di) hi = -1.0;  // this axis cannot stop: no length works
        continue;
      }
      double a = (s_prev[i] - di) / ui;
      double b = (s_prev[i] + di) / ui;
      if (a > b) std::swap(a, b);
      lo = std::max(lo, a);
      hi = std::min(hi, b);
    }
    if (lo <= hi) {
      const double chosen = std::clamp(sigma, lo, hi);
      if (chosen != sigma) out.flags |= kAccelLimited;
      out.step = u * chosen;
      // Guard the interval ends against rounding: re-check every axis.
      bool ok = true;
      for (int i = 0; i < 3; ++i) {
        ok = ok && std::abs(out.step[i] - s_prev[i]) <= lim.max_dstep_mm[i] &&
             std::abs(out.step[i]) <= lim.max_step_mm[i];
      }
      if (ok) return out;
    }
    desired = u * sigma;
  }
  // The direction cannot be kept this period (the tool is turning or
  // reversing faster than it can accelerate): scale the velocity change by
  // its largest per-axis ratio, so the acceleration keeps its direction and
  // the path bends smoothly toward the goal.
  const Eigen::Vector3d dv = desired - s_prev;
  double lambda = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double a = std::abs(dv[i]);
    if (a > lim.max_dstep_mm[i]) lambda = std::min(lambda, lim.max_dstep_mm[i] / a);
  }
  if (lambda < 1.0) out.flags |= kAccelLimited;
  out.step = s_prev + dv * lambda;
  // s_prev and desired both respect the speed bound, so their convex
  // combination does; clamp only the last ulp.
  for (int i = 0; i < 3; ++i) {
    out.step[i] = std::clamp(out.step[i], -lim.max_step_mm[i], lim.max_step_mm[i]);
  }
  return out;
}

}  // namespace telemill
