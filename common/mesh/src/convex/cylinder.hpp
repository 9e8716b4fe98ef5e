#pragma once
// A cylinder core with no margin (a flat end mill) against a hull, decided
// or measured in closed form where GJK would circle its rim.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

#include "convex/tool_core.hpp"

namespace telemill::mesh {

// The outcome of a test that may decline to decide.
enum class Verdict { no, yes, undecided };

namespace detail {

// How near the hull of the 2-D points s[0..m) comes to the origin, against
// two radii r_in <= r_out: 0 beyond r_out, 1 within r_out but beyond r_in,
// 2 within r_in, -1 undecided. GJK in the plane, where the hull is a
// polygon and the origin a point, so it ends after a few exact steps (there
// is no curved rim to circle); undecided only where rounding stalls it.
inline int hull2_near(const std::array<Eigen::Vector2d, 36>& s, int m, double r_in, double r_out) {
  using V2 = Eigen::Vector2d;
  const double in2 = r_in * r_in, out2 = r_out * r_out;
  std::array<V2, 2> w{s[0], s[0]};  // w[1] is read only once n == 2 has set it
  int n = 1;
  V2 v = s[0];
  auto cross = [](const V2& p, const V2& q) { return p.x() * q.y() - p.y() * q.x(); };
  // The point of segment p q nearest the origin, at p + t (q - p).
  auto on_segment = [](const V2& p, const V2& q, double& t) {
    const V2 e = q - p;
    const double ee = e.squaredNorm();
    t = ee > 0.0 ? std::clamp(-p.dot(e) / ee, 0.0, 1.0) : 0.0;
    return V2(p + t * e);
  };
  for (int iter = 0; iter < 32; ++iter) {
    // |v| is the distance to a point of the hull: an upper bound.
    const double vv = v.squaredNorm();
    if (vv <= in2) return 2;
    int k = 0;
    double vw = v.dot(s[0]);
    for (int i = 1; i < m; ++i) {
      const double dot = v.dot(s[static_cast<std::size_t>(i)]);
      if (dot < vw) {
        vw = dot;
        k = i;
      }
    }
    // The whole hull lies beyond the line normal to v through the support
    // point, vw / |v| from the origin: a lower bound.
    if (vw > 0.0 && vw * vw > out2 * vv) return 0;
    if (vv <= out2 && vw > 0.0 && vw * vw > in2 * vv) return 1;
    // No point of the hull is nearer along v than v's own: |v| is the
    // distance, to rounding.
    if (vv - vw <= 1e-14 * vv) return vv <= out2 ? 1 : 0;
    const V2 p = s[static_cast<std::size_t>(k)];
    if (n == 1) {
      double t = 0.0;
      v = on_segment(w[0], p, t);
      if (t >= 1.0) {
        w[0] = p;
      } else if (t > 0.0) {
        w[1] = p;
        n = 2;
      }
      continue;
    }
    // The triangle w0 w1 p holds the origin: the distance is 0.
    const double area = cross(w[1] - w[0], p - w[0]);
    if (area != 0.0 && cross(w[1] - w[0], -w[0]) * area >= 0.0 && cross(p - w[1], -w[1]) * area >= 0.0 &&
        cross(w[0] - p, -p) * area >= 0.0)
      return 2;
    // Otherwise the nearest point is on an edge through the new point (the
    // old edge's is v, which the new point improves on; an old vertex alone
    // is no nearer than v, and the test below ends such a run).
    double t0 = 0.0, t1 = 0.0;
    const V2 q0 = on_segment(w[0], p, t0), q1 = on_segment(w[1], p, t1);
    const bool first = q0.squaredNorm() <= q1.squaredNorm();
    const V2 q = first ? q0 : q1;
    if (!(q.squaredNorm() < vv)) return -1;
    v = q;
    if ((first ? t0 : t1) >= 1.0) {
      w[0] = p;
      n = 1;
    } else {
      if (!first) w[0] = w[1];
      w[1] = p;
    }
  }
  return -1;
}

// The hull h cut to the heights lo .. hi, seen from above, relative to the
// point xy: the hull of its points inside the heights and of the points
// where the segments between them cross the two levels (every edge of a
// hull joins two of its points). Returns the number of points.
inline int cut_to_heights(const PointHull& h, double lo, double hi, const Eigen::Vector2d& xy,
                          std::array<Eigen::Vector2d, 36>& s) {
  int m = 0;
  for (int i = 0; i < h.n; ++i) {
    const Eigen::Vector3d& p = h.p[static_cast<std::size_t>(i)];
    if (p.z() >= lo && p.z() <= hi) s[static_cast<std::size_t>(m++)] = p.head<2>() - xy;
  }
  auto cross_levels = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
    for (const double level : {lo, hi}) {
      if ((p.z() < level && q.z() > level) || (p.z() > level && q.z() < level))
        s[static_cast<std::size_t>(m++)] = (p + (level - p.z()) / (q.z() - p.z()) * (q - p)).head<2>() - xy;
    }
  };
  if (h.prism && h.n == 6) {
    static constexpr std::array<std::array<int, 2>, 9> kEdges{
        {{0, 1}, {1, 2}, {0, 2}, {3, 4}, {4, 5}, {3, 5}, {0, 3}, {1, 4}, {2, 5}}};
    for (const auto& e : kEdges) cross_levels(h.p[static_cast<std::size_t>(e[0])], h.p[static_cast<std::size_t>(e[1])]);
    return m;
  }
  for (int i = 0; i < h.n; ++i) {
    for (int j = i + 1; j < h.n; ++j) cross_levels(h.p[static_cast<std::size_t>(i)], h.p[static_cast<std::size_t>(j)]);
  }
  return m;
}

}  // namespace detail

// Whether a cylinder core with no margin (a flat end mill) comes within
// threshold_mm of the hull, decided without GJK in space, where a run
// circles the cylinder's rim for several iterations near contact, each
// dearer than this whole test. The points within t of the cylinder lie
// inside the cylinder grown by t in radius and in height, and hold both
// the one grown in radius only and the one grown in height only: the three
// differ only around the rims. A cylinder is a disc times a range of
// heights, so whether the hull meets each of them is a question in the
// plane, about the hull cut to those heights: polygonal, answered in a few
// exact steps. Undecided for a core with a margin, or for a hull that comes
// that near only around the rims (GJK decides those).
inline Verdict cylinder_within(const ToolCore& c, const PointHull& h, double threshold_mm) {
  if (c.margin != 0.0 || !(c.a > 0.0) || !(threshold_mm > 0.0)) return Verdict::undecided;
  std::array<Eigen::Vector2d, 36> s;
  const double t = threshold_mm;
  int m = detail::cut_to_heights(h, c.z0 - t, c.z1 + t, c.axis_xy, s);
  if (m == 0) return Verdict::no;  // the hull passes wholly above or below
  const int tall = detail::hull2_near(s, m, c.a, c.a + t);
  if (tall == 0) return Verdict::no;
  if (tall == 2) return Verdict::yes;
  if (tall < 0) return Verdict::undecided;
  m = detail::cut_to_heights(h, c.z0, c.z1, c.axis_xy, s);
  if (m > 0 && detail::hull2_near(s, m, c.a + t, c.a + t) == 2) return Verdict::yes;
  return Verdict::undecided;
}

namespace detail {

// The distance from the segment p + s v (s in [0, 1]) to a cylinder with no
// margin, and the segment's nearest point. The distance from a point to the
// cylinder is max(0, r - a) horizontally (r from the axis) and the gap to
// the heights vertically; along a segment it is convex. Its pieces, split
// where the segment crosses the radius or a height, are linear (inside the
// radius, under or over the disc), the horizontal distance alone (beside
// the side) or the distance to a rim (both): the last is smooth and
// convex, minimised by safeguarded Newton steps. False where the segment
// enters the cylinder.
inline bool segment_cylinder_distance(const ToolCore& c, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                      double& distance, double& at) {
  const Eigen::Vector2d w0(p.x() - c.axis_xy.x(), p.y() - c.axis_xy.y()), vxy(v.x(), v.y());
  const double qa = vxy.squaredNorm(), qb = w0.dot(vxy), qc = w0.squaredNorm() - c.a * c.a;
  std::array<double, 6> cut{0.0, 1.0, 0.0, 0.0, 0.0, 0.0};
  int m = 2;
  auto add = [&](double s) {
    if (s > 0.0 && s < 1.0) cut[static_cast<std::size_t>(m++)] = s;
  };
  if (qa > 0.0) {
    const double disc = qb * qb - qa * qc;
    if (disc > 0.0) {
      const double root = std::sqrt(disc);
      add((-qb - root) / qa);
      add((-qb + root) / qa);
    }
  }
  if (v.z() != 0.0) {
    add((c.z0 - p.z()) / v.z());
    add((c.z1 - p.z()) / v.z());
  }
  for (int i = 1; i < m; ++i) {  // at most six: an insertion sort
    for (int j = i; j > 0 && cut[static_cast<std::size_t>(j)] < cut[static_cast<std::size_t>(j - 1)]; --j)
      std::swap(cut[static_cast<std::size_t>(j)], cut[static_cast<std::size_t>(j - 1)]);
  }
  // The squared distance at s.
  auto dist2 = [&](double s) {
    const Eigen::Vector2d w = w0 + s * vxy;
    const double h = std::max(0.0, w.norm() - c.a);
    const double z = p.z() + s * v.z();
    const double g = std::max(std::max(c.z0 - z, z - c.z1), 0.0);
    return h * h + g * g;
  };
  double best = std::numeric_limits<double>::infinity(), best_s = 0.0;
  auto consider = [&](double s) {
    const double d2 = dist2(s);
    if (d2 < best) {
      best = d2;
      best_s = s;
    }
  };
  for (int i = 0; i + 1 < m; ++i) {
    const double lo = cut[static_cast<std::size_t>(i)], hi = cut[static_cast<std::size_t>(i + 1)];
    consider(lo);
    consider(hi);
    if (!(hi > lo)) continue;
    const double mid = 0.5 * (lo + hi);
    const Eigen::Vector2d wm = w0 + mid * vxy;
    const double zm = p.z() + mid * v.z();
    const bool outside = wm.squaredNorm() > c.a * c.a;
    const bool below = zm < c.z0;
    const bool above = zm > c.z1;
    if (!outside && !below && !above) return false;  // the segment enters the cylinder
    if (!outside) continue;                          // linear: an end is nearest
    if (!below && !above) {
      // Beside the side: nearest where the segment passes nearest the axis.
      if (qa > 0.0) consider(std::clamp(-qb / qa, lo, hi));
      continue;
    }
    // By a rim: the squared distance (r - a)^2 + dz^2, smooth and convex;
    // its slope and curvature at s.
    const double dz_ds = below ? -v.z() : v.z();
    auto slope = [&](double s, double& curv) {
      const Eigen::Vector2d w = w0 + s * vxy;
      const double r = w.norm();
      const double dr = w.dot(vxy) / r;
      const double ddr = (qa - dr * dr) / r;
      const double z = p.z() + s * v.z();
      const double dz = below ? c.z0 - z : z - c.z1;
      curv = 2.0 * (dr * dr + (r - c.a) * ddr + dz_ds * dz_ds);
      return 2.0 * ((r - c.a) * dr + dz * dz_ds);
    };
    double curv = 0.0;
    double a = lo, b = hi;
    if (slope(a, curv) >= 0.0 || slope(b, curv) <= 0.0) continue;  // an end is nearest
    double s = mid;
    for (int k = 0; k < 60 && b - a > 1e-15; ++k) {
      const double g = slope(s, curv);
      if (g == 0.0) break;
      (g < 0.0 ? a : b) = s;
      double next = curv > 0.0 ? s - g / curv : 0.5 * (a + b);
      if (!(next > a && next < b)) next = 0.5 * (a + b);
      if (next == s) break;
      s = next;
    }
    consider(s);
  }
  distance = std::sqrt(best);
  at = best_s;
  return true;
}

}  // namespace detail

// The distance from a core with no margin (a flat end mill's cylinder) to
// the triangle p0 p1 p2 (unit normal n_unit, either way), exact up to
// rounding, and the unit normal from the triangle toward the core. The
// distance is either the plane's (the cylinder lies on one side of it and
// its support away from the plane projects into the triangle) or it is
// reached on an edge, where it is a convex function of one variable
// (segment_cylinder_distance). False where the distance is below 1e-7 mm
// (a direction between nearest points is lost in rounding there) or the
// cylinder meets the triangle: GJK decides those. GJK, converging on the
// cylinder's rim, takes some ten iterations for the same answer.
inline bool cylinder_triangle_distance(const ToolCore& c, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                       const Eigen::Vector3d& p2, const Eigen::Vector3d& n_unit, double& distance,
                                       Eigen::Vector3d& normal) {
  constexpr double kLeastMm = 1e-7;
  if (c.margin != 0.0 || !(c.a > 0.0) || !(n_unit.squaredNorm() > 0.5)) return false;
  const double mid_z = 0.5 * (c.z0 + c.z1);
  Eigen::Vector3d n = n_unit;
  if (n.x() * (c.axis_xy.x() - p0.x()) + n.y() * (c.axis_xy.y() - p0.y()) + n.z() * (mid_z - p0.z()) < 0.0) n = -n;
  // The cylinder's point nearest the plane: its support away from n (for a
  // level or upright face, the middle of the disc or side it then lies on).
  const double hxy = std::sqrt(n.x() * n.x() + n.y() * n.y());
  Eigen::Vector3d s(c.axis_xy.x(), c.axis_xy.y(), n.z() > 0.0 ? c.z0 : (n.z() < 0.0 ? c.z1 : mid_z));
  if (hxy > 0.0) {
    s.x() -= c.a * n.x() / hxy;
    s.y() -= c.a * n.y() / hxy;
  }
  const double f = n.dot(s - p0);
  const Eigen::Vector3d e0 = p1 - p0, e1 = p2 - p1, e2 = p0 - p2;
  if (f > kLeastMm) {
    const Eigen::Vector3d q = s - f * n;
    const Eigen::Vector3d m = e0.cross(-e2);
    if (m.dot(e0.cross(q - p0)) >= 0.0 && m.dot(e1.cross(q - p1)) >= 0.0 && m.dot(e2.cross(q - p2)) >= 0.0) {
      distance = f;
      normal = n;
      return true;
    }
  }
  // Otherwise the distance, convex over the plane, is least off the
  // triangle (at the foot, or where the cylinder meets the plane), so over
  // the triangle it is least on its boundary: unless the cylinder pierces
  // the triangle's inside, which the plane test below rules out.
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d at = p0;
  const std::array<const Eigen::Vector3d*, 3> from{&p0, &p1, &p2};
  const std::array<const Eigen::Vector3d*, 3> edge{&e0, &e1, &e2};
  for (std::size_t i = 0; i < 3; ++i) {
    // An edge whose heights, or whose shadow from above, keep it farther
    // than the nearest edge so far cannot beat it: skipped unsearched.
    if (best < std::numeric_limits<double>::infinity()) {
      const Eigen::Vector3d& p = *from[i];
      const Eigen::Vector3d q = p + *edge[i];
      const double up = std::max(std::max(c.z0 - std::max(p.z(), q.z()), std::min(p.z(), q.z()) - c.z1), 0.0);
      if (up > best) continue;
      const Eigen::Vector2d w(p.x() - c.axis_xy.x(), p.y() - c.axis_xy.y()), v(edge[i]->x(), edge[i]->y());
      const double vv = v.squaredNorm();
      const double k = vv > 0.0 ? std::clamp(-w.dot(v) / vv, 0.0, 1.0) : 0.0;
      if ((w + k * v).norm() - c.a > best) continue;
    }
    double d = 0.0, t = 0.0;
    if (!detail::segment_cylinder_distance(c, *from[i], *edge[i], d, t)) return false;
    if (d < best) {
      best = d;
      at = *from[i] + t * *edge[i];
    }
  }
  if (!(best > kLeastMm)) return false;
  if (!(f > kLeastMm)) {
    PointHull tri;
    tri.p[0] = p0;
    tri.p[1] = p1;
    tri.p[2] = p2;
    tri.n = 3;
    if (cylinder_within(c, tri, kLeastMm) != Verdict::no) return false;
  }
  // The cylinder's point nearest `at`: clamped to the radius and heights.
  Eigen::Vector2d w(at.x() - c.axis_xy.x(), at.y() - c.axis_xy.y());
  const double r = w.norm();
  if (r > c.a) w *= c.a / r;
  const Eigen::Vector3d on_core(c.axis_xy.x() + w.x(), c.axis_xy.y() + w.y(), std::clamp(at.z(), c.z0, c.z1));
  const Eigen::Vector3d sep = on_core - at;
  const double len = sep.norm();
  if (!(len > 0.0)) return false;
  distance = best;
  normal = sep / len;
  return true;
}

}  // namespace telemill::mesh
