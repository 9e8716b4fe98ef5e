#pragma once
// The exact culls of the mesh queries: box tests against the box the tool's
// core sweeps, the stick bound for long moves, and plane tests along node
// slabs, triangle planes and contact normals. Each is a lower bound on the
// distance, so culling by it changes no answer, only the cost.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

#include "convex/bounds.hpp"
#include "convex/tool_core.hpp"
#include "telemill/mesh/triangle_bvh.hpp"

namespace telemill::mesh {

// Unit directions a query also culls along, beside the boxes: the contact
// normals of a search. Any direction is correct; near a convex contact the
// contact normal culls most of what the boxes let through.
struct CullAxes {
  std::array<Eigen::Vector3d, 4> n;
  int count{0};
};

// The core (without its margin) moving by d, as the box tests see it: the
// box its axis sweeps, its disc's radius and its heights, swept. Made once
// per query (and per narrowing), so that each box test is a comparison of
// two boxes instead of growing every box by the move first.
struct SweptAxis {
  SweptAxis(const ToolCore& c, const Eigen::Vector3d& d)
      : x0(c.axis_xy.x() + std::min(d.x(), 0.0)),
        x1(c.axis_xy.x() + std::max(d.x(), 0.0)),
        y0(c.axis_xy.y() + std::min(d.y(), 0.0)),
        y1(c.axis_xy.y() + std::max(d.y(), 0.0)),
        z0(c.z0 + std::min(d.z(), 0.0)),
        z1(c.z1 + std::max(d.z(), 0.0)),
        a(c.a) {}
  explicit SweptAxis(const ToolCore& c) : SweptAxis(c, Eigen::Vector3d::Zero()) {}
  double x0, x1, y0, y1, z0, z1, a;
};

// Squared distance between the swept core (without its margin) and a box.
// Both are a 2-D set times a z-interval, so the distance splits into a
// horizontal and a vertical part. It stays squared, without the square
// roots, because every node of every traversal makes this test.
[[gnu::always_inline]] inline double box_gap2(const SweptAxis& c, const Eigen::Vector3d& lo,
                                              const Eigen::Vector3d& hi) {
  const double dx = std::max({lo.x() - c.x1, 0.0, c.x0 - hi.x()});
  const double dy = std::max({lo.y() - c.y1, 0.0, c.y0 - hi.y()});
  const double gz = std::max({lo.z() - c.z1, 0.0, c.z0 - hi.z()});
  double gxy2 = dx * dx + dy * dy;
  if (c.a > 0.0) {
    // A box within the disc's reach horizontally (most boxes a query meets
    // lie under or beside the tool) has no horizontal gap, and needs no
    // square root: the correctly rounded root of a.a is a itself, so this
    // is the value the root below would give, bit for bit.
    if (gxy2 <= c.a * c.a) {
      gxy2 = 0.0;
    } else {
      const double gxy = std::sqrt(gxy2) - c.a;
      gxy2 = gxy * gxy;
    }
  }
  return gxy2 + gz * gz;
}

// Whether the tool (core grown by its margin) is at least `threshold` from a box.
inline bool box_far(const ToolCore& c, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double threshold) {
  const double reach = threshold + c.margin;
  if (reach <= 0.0) return true;
  return box_gap2(SweptAxis(c), lo, hi) >= reach * reach;
}

// The same bound for a box (its centre and half-diagonal).
inline double swept_box_lower_bound(const ToolCore& c, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                    const Eigen::Vector3d& d, double enough) {
  return swept_ball_lower_bound(c, 0.5 * (lo + hi), d, 0.5 * (hi - lo).norm(), enough);
}

// A tool (core c) moving by d, for the swept box tests.
struct MovingCore {
  MovingCore(const ToolCore& core, const Eigen::Vector3d& move)
      : c(core), d(move), d_norm(move.norm()), axis(core, move) {}
  ToolCore c;
  Eigen::Vector3d d;
  double d_norm;
  SweptAxis axis;
};

// Swept-box rejection: the box against the box the core sweeps, and, when
// the move is long against the box, the stick bound as well. `gap2`, when
// given, gets the squared gap (box_gap2), an ordering key for the walk.
[[gnu::always_inline]] inline bool swept_box_far(const MovingCore& m, const Eigen::Vector3d& lo,
                                                 const Eigen::Vector3d& hi, double threshold, double* gap2 = nullptr) {
  const ToolCore& c = m.c;
  const Eigen::Vector3d& d = m.d;
  const double d_norm = m.d_norm;
  const double reach = threshold + c.margin;
  if (reach <= 0.0) return true;
  const double g2 = box_gap2(m.axis, lo, hi);
  if (gap2) *gap2 = g2;
  if (g2 >= reach * reach) return true;
  // Worth its cost only when the move is long against the box (compared
  // squared: this runs for every node and triangle a swept query meets).
  return d_norm * d_norm > 4.0 * (hi - lo).squaredNorm() && swept_box_lower_bound(c, lo, hi, d, threshold) >= threshold;
}

// Cull tests by planes, beside the boxes. Along any unit direction n the
// tool swept over a move spans tool_extent_along(); whatever lies wholly
// beyond that span by the threshold is at least the threshold away. Boxes,
// aligned to the coordinate axes, bound a sloping patch of fine facets badly
// (their corners stand off the patch by up to the box's height), so under a
// tool on a curved part most triangles near it pass their box test. Two
// kinds of plane see what the boxes cannot:
// - the node's slab (TriangleBvh), along the mean normal of its triangles,
//   and a triangle's own plane: a concave patch lies below the tool's
//   tangent plane at the patch, and the tool above it;
// - the search's contact normals (CullAxes): on a convex surface the
//   tangent plane at the contact has the whole neighbourhood below it.
// The guard keeps them from ever culling what GJK, good to 1e-7 mm on flat
// hulls, would still call a hit, so the answers stay GJK's.
constexpr double kPlaneGuardMm = 1e-6;

class PlaneCulls {
 public:
  // For the tool (core c) moving by d, and hits closer than threshold_mm.
  PlaneCulls(bool enabled, const CullAxes& axes, const ToolCore& c, const Eigen::Vector3d& d, double threshold_mm)
      : enabled_(enabled), core_(c), d_(d), gap_(threshold_mm + kPlaneGuardMm), count_(enabled ? axes.count : 0) {
    // Only the axes in use: the rest of the array is never set.
    for (int i = 0; i < count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      n_[k] = axes.n[k];
      limit_[k] = tool_extent_along(core_, n_[k], d_).lo - gap_;
    }
  }
  bool node_far(const BvhNode& nd) const {
    if (!enabled_) return false;
    if (slab_far(nd.n, nd.dmin, nd.dmax)) return true;
    const Eigen::Vector3d c = 0.5 * (nd.lo + nd.hi), h = 0.5 * (nd.hi - nd.lo);
    for (int i = 0; i < count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (n_[k].dot(c) + n_[k].cwiseAbs().dot(h) <= limit_[k]) return true;
    }
    return false;
  }
  // A triangle, by the contact normals and by its own plane.
  bool triangle_far(const Triangle& t, const TrianglePlane& own) const {
    return enabled_ && (axes_far(t) || slab_far(own.n, own.dmin, own.dmax));
  }

 private:
  bool axes_far(const Triangle& t) const {
    for (int i = 0; i < count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (std::max({n_[k].dot(t.a), n_[k].dot(t.b), n_[k].dot(t.c)}) <= limit_[k]) return true;
    }
    return false;
  }
  // The tool stays clear of the slab dmin <= n . p <= dmax, on either side.
  bool slab_far(const Eigen::Vector3d& n, double dmin, double dmax) const {
    const Extent e = tool_extent_along(core_, n, d_);
    return e.lo - dmax >= gap_ || dmin - e.hi >= gap_;
  }

  bool enabled_;
  ToolCore core_;
  Eigen::Vector3d d_;
  double gap_;
  std::array<Eigen::Vector3d, 4> n_;
  std::array<double, 4> limit_{};
  int count_;
};

// A walk's cull for a tool standing still, about what comes within
// threshold_mm of it: a node goes when its box or its slab keeps that far,
// and its key is the box's squared gap. No contact normals to cull along:
// the node slabs, and for the leaves the triangles' own planes (`planes`).
struct StaticCull {
  StaticCull(bool plane_culls, const ToolCore& c, double threshold_mm)
      : axis(c),
        reach2((threshold_mm + c.margin) * (threshold_mm + c.margin)),
        planes(plane_culls, CullAxes{}, c, Eigen::Vector3d::Zero(), threshold_mm) {}
  bool operator()(const BvhNode& nd, double& key) const {
    key = box_gap2(axis, nd.lo, nd.hi);
    return key >= reach2 || planes.node_far(nd);
  }
  SweptAxis axis;
  double reach2;
  PlaneCulls planes;
};

// The contact normals a search keeps, as the axes its queries cull along.
inline CullAxes axes_of(const std::array<Eigen::Vector3d, 3>& normals, int count) {
  CullAxes axes;
  for (int i = 0; i < count; ++i) axes.n[static_cast<std::size_t>(axes.count++)] = normals[static_cast<std::size_t>(i)];
  return axes;
}

// The triangle's own box: an exact, cheap rejection before GJK.
inline Eigen::Vector3d lo_of(const Triangle& t) {
  return t.a.cwiseMin(t.b).cwiseMin(t.c);
}
inline Eigen::Vector3d hi_of(const Triangle& t) {
  return t.a.cwiseMax(t.b).cwiseMax(t.c);
}

inline PointHull hull_of(const Triangle& t) {
  PointHull h;
  h.p[0] = t.a;
  h.p[1] = t.b;
  h.p[2] = t.c;
  h.n = 3;
  return h;
}

// The triangle seen from a tool moving by d: its hull with its copy shifted by -d.
inline PointHull swept_hull_of(const Triangle& t, const Eigen::Vector3d& d) {
  PointHull h;
  h.p[0] = t.a;
  h.p[1] = t.b;
  h.p[2] = t.c;
  h.p[3] = t.a - d;
  h.p[4] = t.b - d;
  h.p[5] = t.c - d;
  h.n = 6;
  h.prism = true;
  return h;
}

}  // namespace telemill::mesh
