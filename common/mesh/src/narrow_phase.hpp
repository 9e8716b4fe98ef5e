#pragma once
// The narrow phase: whether the tool comes within a threshold of a triangle
// (or of its sweep), its distance, and the contact normal where it touches.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "convex/cylinder.hpp"
#include "convex/gjk.hpp"
#include "convex/tool_core.hpp"
#include "culls.hpp"
#include "telemill/mesh/triangle_bvh.hpp"

namespace telemill::mesh {

inline double tool_distance(const ToolCore& c, const PointHull& h) {
  return gjk_distance(c, h).distance - c.margin;
}

// tool_distance(c, h) < threshold, settled as early as GJK's bounds allow.
inline bool tool_closer_than(const ToolCore& c, const PointHull& h, double threshold_mm) {
  return gjk_distance_below(c, h, threshold_mm + c.margin);
}

// Whether the tool (core c and its margin) comes within threshold_mm of the
// hull, decided in the plane (cylinder_within) where that can: the tool
// comes within t of it where its core, margin aside, comes within t plus
// the margin. For a bull-nose tool that decides the tests against its side
// and its flat end, off the rims' half a millimetre, exactly, where GJK is
// good to 1e-9 mm: a tool resting against a wall 5.6e-11 mm inside the
// touch tool was free by GJK on the start and met by GJK on every move from
// it, and stood still for 30 steps. Undecided for a core with no disc.
inline Verdict cylinder_verdict(const ToolCore& c, const PointHull& h, double threshold_mm) {
  ToolCore bare = c;
  bare.margin = 0.0;
  return cylinder_within(bare, h, threshold_mm + c.margin);
}

// The same as tool_closer_than(), decided in the plane where
// `exact_cylinders` asks for it and it can.
inline bool tool_closer_than(const ToolCore& c, const PointHull& h, double threshold_mm, bool exact_cylinders) {
  if (exact_cylinders) {
    const Verdict v = cylinder_verdict(c, h, threshold_mm);
    if (v != Verdict::undecided) return v == Verdict::yes;
  }
  return tool_closer_than(c, h, threshold_mm);
}

// A second opinion on a swept hit, from the start alone. GJK on the hull of
// a long move is ill-conditioned near contact: for a start that touches a
// facet within 1e-10 mm and moves away from it, it put the swept tool
// 1.2e-10 mm inside, and every move from there was refused. Touching within
// rounding is where the braking guard leaves the tool, so this decides
// whether it can leave. For a tool with a margin (a ball or a corner radius)
// the core stands that far off the triangle, so its distance there is well
// conditioned. That distance is convex along a translation, with slope
// d . n at the start (n the unit separation), so a move that leaves along n
// never comes nearer than the start. GJK's own bounds (the distance lies
// between its separating plane's gap and its result) put the separation s
// it returns within e = acos(gap / distance) of n, so a move with
// d . s > 2 e |d| leaves. Near contact e is some 1e-5 rad: a bull-nose tool
// resting on a wall 1.01e-12 mm beyond the threshold, drawn away at 2e-4
// rad, stood still under a fixed slope of 1e-2. A flat end mill touches
// with its core, where the separation is lost in rounding: no second
// opinion.
constexpr double kLeaveMarginMm = 1e-3;

inline bool leaves_along_separation(const ToolCore& c, const Triangle& t, const Eigen::Vector3d& d,
                                    double threshold_mm) {
  if (c.margin < kLeaveMarginMm) return false;
  const GjkResult g = gjk_distance(c, hull_of(t));
  if (!(g.distance - c.margin >= threshold_mm) || !(g.lower > 0.0)) return false;
  const double cos_bound = std::min(1.0, g.lower / g.distance);
  const double error_rad = std::sqrt(1.0 - cos_bound * cos_bound);
  return d.dot(g.separation) > (2.0 * error_rad + 1e-9) * d.norm() * g.separation.norm();
}

// The contact normal (C-space, away from the triangle) of a core at core
// distance g.distance from it: GJK's separation direction. A core that
// touches (a flat end mill has no margin, so it touches with its core) gives
// that direction only to 1e-9 mm over a vanishing gap, or none: at an edge
// the valid normals fill a cone, and the face normal is
// the wrong one when the tool touches the edge with its side (it forbids
// sliding down the other face, and the tool stayed put). So a core closer
// than 1e-7 mm takes the direction from a copy shrunk by 1e-6 mm, where the
// gap is defined, or, overlapping deeper, by 1e-5 mm; only a deeper overlap
// still falls back to the face normal. The smaller shrink comes first
// because a shrunk copy can lose the feature the tool touches: a flat end
// mill whose rim lay on a wall's top face 1.7e-6 mm past its edge, shrunk
// by 1e-5 mm, lay wholly past the edge, whose slanted normal forbade both
// the slide over the top and (with the wall's side) the way down.
inline Eigen::Vector3d contact_normal(const ToolCore& c, const PointHull& h, const GjkResult& g, const Triangle& t) {
  constexpr double kTrustMm = 1e-7;
  if (g.distance >= kTrustMm && g.separation.norm() > 1e-12) return g.separation.normalized();
  for (const double shrink_mm : {1e-6, 1e-5}) {
    ToolCore shrunk = c;
    shrunk.a = std::max(0.0, c.a - shrink_mm);
    shrunk.z0 += shrink_mm;
    shrunk.z1 -= shrink_mm;
    const GjkResult gs = gjk_distance(shrunk, h);
    if (gs.distance > 1e-12 && gs.separation.norm() > 1e-12) return gs.separation.normalized();
  }
  Eigen::Vector3d fn = (t.b - t.a).cross(t.c - t.a).normalized();
  const Eigen::Vector3d centre(c.axis_xy.x(), c.axis_xy.y(), 0.5 * (c.z0 + c.z1));
  if (fn.dot(centre - t.a) < 0.0) fn = -fn;
  return fn;
}

// For a core with no margin (a flat end mill), whose tests are decided
// exactly in the plane (cylinder_within): a contact normal within 1e-6 rad
// of one that its contacts have exactly, taken as that one. Those are the
// face's own normal (the tool on the face), straight up or down (its bottom
// or top on an edge or a corner), and level (its side on one). Near such a
// contact it is the right one (elsewhere it bounds the cone of valid ones),
// and GJK's direction is off by up to some 1e-9 rad: a slide along a level
// face by 0.4 mm sank 3.5e-10 mm, into a judge that the start, resting a
// rounding away from it, cleared by 7e-12, and the exact judge (as
// sweep_collides() would) refused every move from there. The other tools'
// tests are GJK's, with its error.
inline Eigen::Vector3d snapped_normal(const Eigen::Vector3d& n, const ToolCore& c, const Triangle& t,
                                      const TrianglePlane& plane) {
  constexpr double kSnapCos = 1.0 - 5e-13;  // cos(1e-6 rad)
  constexpr double kSnapSin = 1e-6;
  const Eigen::Vector3d centre(c.axis_xy.x(), c.axis_xy.y(), 0.5 * (c.z0 + c.z1));
  const Eigen::Vector3d fn = plane.n.dot(centre - t.a) < 0.0 ? Eigen::Vector3d(-plane.n) : plane.n;
  if (n.dot(fn) >= kSnapCos) return fn;
  if (std::abs(n.z()) >= kSnapCos) return Eigen::Vector3d(0.0, 0.0, n.z() > 0.0 ? 1.0 : -1.0);
  if (std::abs(n.z()) <= kSnapSin) return Eigen::Vector3d(n.x(), n.y(), 0.0).normalized();
  return n;
}

}  // namespace telemill::mesh
