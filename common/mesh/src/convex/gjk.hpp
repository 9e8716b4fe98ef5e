#pragma once
// GJK between a tool core and a point hull: the converged distance, a
// warm-started run for conservative advancement, and a boolean test that
// stops as soon as its bounds settle it.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

#include "convex/simplex.hpp"
#include "convex/tool_core.hpp"

namespace telemill::mesh {

// How a GJK run ended: converged to the tolerance, or stopped early because
// its bounds already settled a comparison with a threshold.
enum class GjkEnd { converged, below, not_below };

namespace detail {

// GJK between the core (without its margin) and the hull. With a positive
// `threshold_mm` it stops as soon as the question "is the distance below the
// threshold?" is settled: |v| is the distance between two points of the two
// sets, an upper bound, and v.w / |v| is the gap of a separating plane, a
// lower bound. Either crossing the threshold decides; most triangles a
// traversal reaches are settled in one or two iterations that way, where
// converging to the tolerance takes many (a flat end mill over a level facet
// circles its rim). An undecided run ends as gjk_distance does, so the
// answer is the same as comparing the converged distance.
//
// With a positive `slack` it stops as soon as the bounds agree to within
// slack times the lower bound's height above `floor_mm`: loose far above the
// floor, to the tolerance at it. A series of runs that only needs the exact
// distance once it comes near a floor (conservative advancement) then pays
// for exactness once.
struct GjkStop {
  double tol_mm{1e-9};
  double threshold_mm{0.0};
  double floor_mm{0.0};
  double slack{0.0};
};

inline GjkEnd gjk_run(const ToolCore& core, const PointHull& hull, const GjkStop& stop, GjkResult& r,
                      GjkSimplex* warm = nullptr) {
  const double tol_mm = stop.tol_mm, threshold_mm = stop.threshold_mm;
  std::array<Eigen::Vector3d, 4> w, a, b;
  std::array<double, 4> lambda{1.0, 0.0, 0.0, 0.0};
  int n = 1;
  Eigen::Vector3d v;
  const Eigen::Vector3d ref = core.reference();
  bool warmed = false;
  if (warm && warm->n > 0 && warm->n < 4) {
    // The last run's simplex, its core points moved with the core. Its
    // closest point is found afresh (the move may change which face holds
    // it); a degenerate one falls back to the cold start.
    n = warm->n;
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      a[k] = ref + warm->a_rel[k];
      b[k] = warm->b[k];
      w[k] = a[k] - b[k];
    }
    warmed = detail::closest_on_simplex_regions(w, a, b, n, v, lambda) && n < 4;
  }
  if (!warmed) {
    n = 1;
    lambda = {1.0, 0.0, 0.0, 0.0};
    a[0] = core.support(Eigen::Vector3d(hull.p[0].x() - core.axis_xy.x(), hull.p[0].y() - core.axis_xy.y(), 0.0) +
                        Eigen::Vector3d(0, 0, hull.p[0].z() - 0.5 * (core.z0 + core.z1)));
    b[0] = hull.p[0];
    w[0] = a[0] - b[0];
    v = w[0];
  }
  // Every exit below that has a simplex leaves it for the next warm start.
  auto keep = [&] {
    if (!warm) return;
    warm->n = n;
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      warm->a_rel[k] = a[k] - ref;
      warm->b[k] = b[k];
    }
  };
  const bool decide = threshold_mm > 0.0;
  const double threshold2 = decide ? threshold_mm * threshold_mm : 0.0;
  for (int iter = 0; iter < 64; ++iter) {
    const double vv = v.squaredNorm();
    if (vv < 1e-24) {
      r.distance = 0.0;
      r.lower = 0.0;
      if (warm) warm->n = 0;
      return GjkEnd::converged;
    }
    if (vv < threshold2) {
      r.distance = std::sqrt(vv);
      r.separation = v;
      keep();
      return GjkEnd::below;
    }
    const Eigen::Vector3d d = -v;
    const Eigen::Vector3d sa = core.support(d);
    const Eigen::Vector3d sb = hull.support(v);
    const Eigen::Vector3d ww = sa - sb;
    const double vn = std::sqrt(vv);
    const double gap = v.dot(ww) / vn;
    r.lower = gap;
    if (decide && gap >= threshold_mm) {
      r.distance = gap;
      r.separation = v;
      keep();
      return GjkEnd::not_below;
    }
    // |v| - (v.w)/|v| bounds the error of |v| as the distance.
    if (vn - gap <= std::max(tol_mm, stop.slack * (gap - stop.floor_mm))) break;
    bool dup = false;
    for (int i = 0; i < n; ++i) {
      if ((w[static_cast<std::size_t>(i)] - ww).squaredNorm() < 1e-28) dup = true;
    }
    if (dup || n == 4) break;
    // The new point goes in at w[n]; the face the solvers find leaves the
    // simplex as it was, so with no progress the closest points still come
    // from the simplex that produced v.
    w[static_cast<std::size_t>(n)] = ww;
    a[static_cast<std::size_t>(n)] = sa;
    b[static_cast<std::size_t>(n)] = sb;
    detail::SimplexFace face;
    const bool ok = detail::nearest_face_by_regions(w, n + 1, face) || detail::nearest_face_by_subsets(w, n + 1, face);
    if (ok && face.n == 4) {
      // The origin is inside the tetrahedron.
      r.distance = 0.0;
      r.lower = 0.0;
      if (warm) warm->n = 0;
      return GjkEnd::converged;
    }
    const Eigen::Vector3d& nv = face.v;
    if (ok && nv.squaredNorm() >= vv) {
      // No progress from the new simplex, though the new point lies below
      // v's plane by more than the tolerance: on a cylinder's rim the
      // support points crowd together and the simplex's closest point is
      // lost in rounding, short of the distance by more than the touch
      // tolerance (CylinderDistanceConvergesPastCrowdedRimPoints). The
      // segment from v's own point (a convex combination, so a point of the
      // sets' difference) to the new point is well conditioned, and GJK goes
      // on from it.
      Eigen::Vector3d av = Eigen::Vector3d::Zero(), bv = Eigen::Vector3d::Zero();
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        av += lambda[k] * a[k];
        bv += lambda[k] * b[k];
      }
      const Eigen::Vector3d wv = av - bv, e = ww - wv;
      const double ee = e.squaredNorm();
      const double t = ee > 0.0 ? std::clamp(-wv.dot(e) / ee, 0.0, 1.0) : 0.0;
      const Eigen::Vector3d sv = wv + t * e;
      if (sv.squaredNorm() < vv) {
        w[0] = wv;
        a[0] = av;
        b[0] = bv;
        w[1] = ww;
        a[1] = sa;
        b[1] = sb;
        lambda = {1.0 - t, t, 0.0, 0.0};
        n = 2;
        v = sv;
        r.lower = 0.0;
        continue;
      }
    }
    if (!ok || nv.squaredNorm() >= vv) break;  // no progress: numerically converged
    detail::keep_face(face, w, a, b, n, lambda);
    v = face.v;
    r.lower = 0.0;  // the last gap was along the previous direction
  }
  r.distance = v.norm();
  r.separation = v;
  r.on_core.setZero();
  r.on_hull.setZero();
  for (int i = 0; i < n; ++i) {
    r.on_core += lambda[static_cast<std::size_t>(i)] * a[static_cast<std::size_t>(i)];
    r.on_hull += lambda[static_cast<std::size_t>(i)] * b[static_cast<std::size_t>(i)];
  }
  keep();
  return GjkEnd::converged;
}

}  // namespace detail

// Distance between the core (without its margin) and the hull. Returns 0 when
// they intersect. Accurate to `tol_mm`.
inline GjkResult gjk_distance(const ToolCore& core, const PointHull& hull, double tol_mm = 1e-9) {
  GjkResult r;
  detail::gjk_run(core, hull, detail::GjkStop{tol_mm}, r);
  return r;
}

// The same, warm-started from `warm` (the simplex a previous run on the same
// hull left, with a core of the same shape anywhere) and leaving its own
// simplex there: a series of runs as the tool moves in small steps past one
// triangle (conservative advancement) starts each run next to its answer,
// and a flat end mill's rim, where a cold run takes some twenty iterations,
// needs a few. Exact (to tol_mm) only near floor_mm: with a positive slack
// the run stops once distance - lower <= slack * (lower - floor_mm); with
// none it converges as gjk_distance does. Its `lower` and
// `separation` are then a separating plane: the core moved by s stays at
// least lower + s . separation / |separation| from the hull, whatever the
// accuracy of `distance`.
inline GjkResult gjk_distance_near(const ToolCore& core, const PointHull& hull, GjkSimplex& warm, double floor_mm,
                                   double slack, double tol_mm = 1e-9) {
  GjkResult r;
  detail::gjk_run(core, hull, detail::GjkStop{tol_mm, 0.0, floor_mm, slack}, r, &warm);
  return r;
}

// How far a direction's plane must clear a threshold to settle it (below):
// some hundred times the rounding of the gap between points some 100 mm from
// the origin.
constexpr double kSeedMarginMm = 1e-12;

// Whether the distance between the core and the hull is below threshold_mm:
// the same answer as comparing gjk_distance(core, hull, tol_mm).distance, but
// settled by GJK's own bounds as soon as they allow.
//
// With `direction` given and not zero (a separation direction, from the
// hull toward the core, such as the last run on the same triangle left),
// its plane is tried first: the gap between the two sets along it is a
// lower bound on the distance. Where it clears the threshold by far more
// than its rounding, the question is settled with the answer any run would
// give, since a run's upper bound never falls below the distance; where the
// tool has hardly moved since, that saves the iterations a cylinder's rim
// costs (some 7 per run for a flat end mill). Otherwise GJK runs as without
// a direction, so the answer is the same bit for bit. `direction` gets the
// direction that decided back.
inline bool gjk_distance_below(const ToolCore& core, const PointHull& hull, double threshold_mm,
                               Eigen::Vector3d* direction = nullptr, double tol_mm = 1e-9) {
  if (!(threshold_mm > 0.0)) return false;
  if (direction && direction->squaredNorm() > 0.0) {
    const Eigen::Vector3d u = direction->normalized();
    if (u.dot(core.support(-u) - hull.support(u)) >= threshold_mm + kSeedMarginMm) {
      *direction = u;
      return false;
    }
  }
  GjkResult r;
  const GjkEnd end = detail::gjk_run(core, hull, detail::GjkStop{tol_mm, threshold_mm}, r);
  if (direction) *direction = r.separation;
  return end == GjkEnd::below || (end == GjkEnd::converged && r.distance < threshold_mm);
}

}  // namespace telemill::mesh
