#pragma once
// An independent collision oracle for the analytic scenes, written in the
// tool's own space (the tool body is a capsule or a cylinder standing on its
// tip, the obstacle is the sphere or the box as placed), not in the
// configuration space the code under test uses. Tests check the code
// against it.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "telemill/core/scenes.hpp"

namespace telemill::test {

// Height of tool body the oracle models above the tip: far more than any
// scene is tall.
inline constexpr double kOracleToolLength_mm = 200.0;

// Signed clearance between the tool with its tip at p and the scene: > 0
// apart, 0 touching, < 0 overlapping (then roughly minus the depth).
inline double clearance(const AnalyticSceneInfo& s, const Eigen::Vector3d& p) {
  double best = p.z() - s.plane_z_mm;  // the tip must stay on or above the plane
  const double r = s.tool.radius_mm;
  const double H = kOracleToolLength_mm;
  if (s.has_sphere) {
    const Eigen::Vector3d c = s.sphere_centre_M.v;
    double gap = 0.0;
    if (s.tool.kind == ToolKind::ball) {
      // Capsule: axis from the ball centre p + r e_z up to p + (r + H) e_z.
      const double z0 = p.z() + r;
      const double zc = std::clamp(c.z(), z0, z0 + H);
      gap = (c - Eigen::Vector3d(p.x(), p.y(), zc)).norm() - r - s.sphere_radius_mm;
    } else {
      // Solid cylinder of radius r from the tip up.
      Eigen::Vector2d d(c.x() - p.x(), c.y() - p.y());
      const double dn = d.norm();
      const Eigen::Vector2d q =
          dn > r ? Eigen::Vector2d(Eigen::Vector2d(p.x(), p.y()) + d * (r / dn)) : Eigen::Vector2d(c.x(), c.y());
      const double zq = std::clamp(c.z(), p.z(), p.z() + H);
      gap = (c - Eigen::Vector3d(q.x(), q.y(), zq)).norm() - s.sphere_radius_mm;
    }
    best = std::min(best, gap);
  }
  if (s.has_wall) {
    const Eigen::Vector3d lo = s.wall_min_M.v;
    const Eigen::Vector3d hi = s.wall_max_M.v;
    const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
    const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
    const double zb = p.z() + r;  // lowest point of the capsule axis
    // The axis runs up from zb; its nearest height to the box is the box's
    // z range clamped to the axis.
    const double z = std::clamp(std::clamp(zb, lo.z(), hi.z()), zb, zb + H);
    const double dz = std::max({lo.z() - z, 0.0, z - hi.z()});
    double gap = std::sqrt(dx * dx + dy * dy + dz * dz) - r;
    if (dx == 0.0 && dy == 0.0 && dz == 0.0) {
      // Axis inside the box: depth is the way out (through a side or the top).
      gap = -std::min({p.x() - lo.x(), hi.x() - p.x(), p.y() - lo.y(), hi.y() - p.y(), hi.z() - zb}) - r;
    }
    best = std::min(best, gap);
  }
  return best;
}

// Smallest clearance along the straight move a -> b: dense samples, then a
// golden-section refinement around the best one (the clearance of each
// convex obstacle is convex along a line, so the refinement finds the dip).
inline double sweep_clearance(const AnalyticSceneInfo& s, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              int samples = 16) {
  double best = std::min(clearance(s, a), clearance(s, b));
  int best_i = 0;
  double best_s = best + 1.0;
  for (int i = 1; i < samples; ++i) {
    const double t = static_cast<double>(i) / samples;
    const double c = clearance(s, a + (b - a) * t);
    if (c < best_s) {
      best_s = c;
      best_i = i;
    }
  }
  best = std::min(best, best_s);
  double lo = std::max(0, best_i - 1) / static_cast<double>(samples);
  double hi = std::min(samples, best_i + 1) / static_cast<double>(samples);
  for (int it = 0; it < 40; ++it) {
    const double m1 = lo + (hi - lo) / 3.0;
    const double m2 = hi - (hi - lo) / 3.0;
    const double c1 = clearance(s, a + (b - a) * m1);
    const double c2 = clearance(s, a + (b - a) * m2);
    best = std::min({best, c1, c2});
    if (c1 < c2) {
      hi = m2;
    } else {
      lo = m1;
    }
  }
  return best;
}

}  // namespace telemill::test
