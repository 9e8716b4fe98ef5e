#pragma once
// Cheap exact bounds on where the tool can be: its extent along a direction,
// and lower bounds on the distance to a ball the tool sweeps past.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

#include "convex/tool_core.hpp"

namespace telemill::mesh {

// The extent of the tool (core grown by its margin), over a move by d, along
// a unit direction n: every point of the swept tool projects into [lo, hi],
// and both ends are reached. The core's axis projects to a segment, which
// the core's radius a and the margin widen by a |n_xy| + margin on each
// side; the move adds n . d on its side. A plane test against anything
// beyond lo or hi is then exact for that direction.
struct Extent {
  double lo, hi;
};
inline Extent tool_extent_along(const ToolCore& c, const Eigen::Vector3d& n, const Eigen::Vector3d& d) {
  const double centre = n.x() * c.axis_xy.x() + n.y() * c.axis_xy.y();
  // A core without a disc (a ball end mill) skips the root: every node of a
  // walk asks this.
  const double side = (c.a > 0.0 ? c.a * std::sqrt(n.x() * n.x() + n.y() * n.y()) : 0.0) + c.margin;
  const double z0 = n.z() * c.z0, z1 = n.z() * c.z1;
  const double along = n.dot(d);
  return {centre - side + std::min(z0, z1) + std::min(0.0, along),
          centre + side + std::max(z0, z1) + std::max(0.0, along)};
}

// Distance from a point to the core (0 inside it).
inline double point_core_distance(const ToolCore& c, const Eigen::Vector3d& q) {
  const double dx = q.x() - c.axis_xy.x(), dy = q.y() - c.axis_xy.y();
  const double h = std::max(0.0, std::sqrt(dx * dx + dy * dy) - c.a);
  const double v = std::max({c.z0 - q.z(), 0.0, q.z() - c.z1});
  return std::sqrt(h * h + v * v);
}

// Squared distance between segments p0 + s u and q0 + t v, s, t in [0, 1]
// (the clamped closed form of Ericson's Real-Time Collision Detection, 5.1.9).
// `s_at`, when given, gets the s of the closest pair.
inline double segment_segment_distance2(const Eigen::Vector3d& p0, const Eigen::Vector3d& u, const Eigen::Vector3d& q0,
                                        const Eigen::Vector3d& v, double* s_at = nullptr) {
  const Eigen::Vector3d r = p0 - q0;
  const double a = u.squaredNorm(), e = v.squaredNorm(), f = v.dot(r);
  double sc = 0.0, tc = 0.0;
  if (s_at) *s_at = 0.0;
  if (a <= 1e-30 && e <= 1e-30) return r.squaredNorm();
  if (a <= 1e-30) {
    tc = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = u.dot(r);
    if (e <= 1e-30) {
      sc = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = u.dot(v), den = a * e - b * b;
      sc = den > 1e-30 * a * e ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      tc = (b * sc + f) / e;
      if (tc < 0.0) {
        tc = 0.0;
        sc = std::clamp(-c / a, 0.0, 1.0);
      } else if (tc > 1.0) {
        tc = 1.0;
        sc = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  if (s_at) *s_at = sc;
  return (p0 + sc * u - (q0 + tc * v)).squaredNorm();
}

// A lower bound on the distance between the tool moving by d and a ball of
// radius rho at centre: the ball swept back by -d is a stick, whose distance
// to the tool is the minimum over t of the distance from centre - t d to the
// core (a convex function of t), less rho and the margin. A swept box's own
// box grows by |d| in every axis, so for a small box and a long move the
// stick is far tighter: it is what keeps a diagonal or descending move from
// testing every triangle under the tool's footprint. For a segment core
// (ball end mill) the minimum is a segment-segment distance in closed form.
// For a cylinder, golden-section search narrows to a bracket of width w
// that holds a minimiser and an evaluated point, so the minimum is within
// |d| w of the best value seen (the function is |d|-Lipschitz in t), and
// that much is subtracted.
//
// The search costs fourteen distances, and most boxes a flat end mill's
// long braking sweeps ask about are culled by none of these bounds. A
// caller that only asks whether the bound reaches `enough` gets the same
// answer from two closed forms first, where they settle it:
// - every point of a cylinder core lies within its radius of its axis, so
//   the stick's distance to the axis, less the radius, is a bound too
//   (exact beside the cylinder, loose above and below its disc);
// - the distance at the stick's point nearest the axis is one the search's
//   best value cannot exceed (it is one of the points it takes), so where
//   that point already falls short, so would the search.
inline double swept_ball_lower_bound(const ToolCore& c, const Eigen::Vector3d& centre, const Eigen::Vector3d& d,
                                     double rho, double enough = std::numeric_limits<double>::infinity()) {
  constexpr double kInvPhi = 0.6180339887498949;
  constexpr int kIterations = 10;
  constexpr double kBracket = 0.008130618755783;  // kInvPhi^10
  const Eigen::Vector3d axis0(c.axis_xy.x(), c.axis_xy.y(), c.z0);
  double t_axis = 0.0;
  const double axis_d2 = segment_segment_distance2(centre, -d, axis0, Eigen::Vector3d(0.0, 0.0, c.z1 - c.z0), &t_axis);
  const double by_axis = std::sqrt(axis_d2) - c.a - rho - c.margin;
  if (c.a == 0.0 || by_axis >= enough) return by_axis;
  auto f = [&](double t) { return point_core_distance(c, centre - t * d); };
  const double slack = kBracket * d.norm() + rho + c.margin;
  const double f_axis = f(t_axis);
  if (std::isfinite(enough) && f_axis - slack < enough) return by_axis;
  double lo = 0.0, hi = 1.0;
  double t1 = hi - kInvPhi * (hi - lo), t2 = lo + kInvPhi * (hi - lo);
  double f1 = f(t1), f2 = f(t2);
  for (int k = 0; k < kIterations; ++k) {
    if (f1 <= f2) {
      hi = t2;
      t2 = t1;
      f2 = f1;
      t1 = hi - kInvPhi * (hi - lo);
      f1 = f(t1);
    } else {
      lo = t1;
      t1 = t2;
      f1 = f2;
      t2 = lo + kInvPhi * (hi - lo);
      f2 = f(t2);
    }
  }
  const double best = std::min({f1, f2, f(0.0), f(1.0), f_axis});
  return std::max(by_axis, best - slack);
}

}  // namespace telemill::mesh
