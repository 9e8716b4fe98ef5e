#pragma once
// Exact distance between the tool and a triangle (or the hull of a triangle
// swept along a move), by GJK on support functions. Pure math, header only so
// the BVH traversal inlines it; no allocation.
//
// Every tool of a 3-axis machine is a vertical "core" cylinder grown by a
// ball: ball end mill = vertical segment + ball(r); flat end mill = cylinder
// of radius r, no ball; bull-nose = cylinder of radius r - rc + ball(rc).
// So one support function serves all three, and distances are exact for all
// three: within the GJK tolerance, 1e-9 mm, but for the runs on a
// cylinder's rim that still stall in rounding (about 1% by more than 1e-8 mm,
// rarely by a few 1e-7 mm; CylinderDistanceConvergesPastCrowdedRimPoints).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace telemill::mesh {

// Vertical cylinder with axis through (x, y), from z0 to z1, radius `a`
// (0 for a segment), grown by `margin` in every direction.
struct ToolCore {
  Eigen::Vector2d axis_xy{0.0, 0.0};
  double z0{0.0}, z1{0.0};
  double a{0.0};
  double margin{0.0};

  // The bottom of the axis: a core's support points move with it.
  Eigen::Vector3d reference() const { return Eigen::Vector3d(axis_xy.x(), axis_xy.y(), z0); }

  Eigen::Vector3d support(const Eigen::Vector3d& d) const {
    Eigen::Vector3d s(axis_xy.x(), axis_xy.y(), d.z() >= 0.0 ? z1 : z0);
    const double h = std::sqrt(d.x() * d.x() + d.y() * d.y());
    if (a > 0.0 && h > 1e-300) {
      s.x() += a * d.x() / h;
      s.y() += a * d.y() / h;
    }
    return s;
  }
};

// Up to 6 points: a triangle, or a triangle and its copy shifted by a move.
struct PointHull {
  std::array<Eigen::Vector3d, 6> p;
  int n{0};
  // p[3..5] are p[0..2] shifted by one vector (a triangle's sweep): every
  // edge of the hull then lies along one of nine of the fifteen pairs (the
  // two triangles' edges and the three shifts), or a run of them in line.
  bool prism{false};

  Eigen::Vector3d support(const Eigen::Vector3d& d) const {
    int best = 0;
    double best_dot = p[0].dot(d);
    for (int i = 1; i < n; ++i) {
      const double v = p[static_cast<std::size_t>(i)].dot(d);
      if (v > best_dot) {
        best_dot = v;
        best = i;
      }
    }
    return p[static_cast<std::size_t>(best)];
  }
};

// A GJK run's final simplex, kept to warm-start the next run on the same
// hull: its core points relative to the core's reference point (so the core
// may move in between) and its hull points.
struct GjkSimplex {
  std::array<Eigen::Vector3d, 4> a_rel, b;
  int n{0};
};

struct GjkResult {
  double distance{0.0};       // between the core and the hull (margin not subtracted)
  Eigen::Vector3d on_core{};  // closest points (meaningful when distance > 0)
  Eigen::Vector3d on_hull{};
  // on_core - on_hull, from the simplex itself (the contact normal's
  // direction); zero where the run ended in overlap.
  Eigen::Vector3d separation{Eigen::Vector3d::Zero()};
  // The gap of the plane normal to `separation` between the two sets: a
  // lower bound on the distance, 0 when unknown.
  double lower{0.0};
};

namespace detail {

// The face of a simplex w[0..n) nearest the origin: its vertices, in
// ascending order, their weights and the nearest point. The solvers below
// find it without touching the simplex, so GJK need not copy its simplex on
// every iteration to fall back on when a new point brings no progress (a
// flat end mill's boolean runs take some 7 iterations); keep_face() then
// drops the other vertices in place (ascending indices never overwrite one
// still to be read). n == 4 means the origin lies inside the tetrahedron.
struct SimplexFace {
  std::array<int, 4> idx{};
  std::array<double, 4> lam{};
  int n{0};
  Eigen::Vector3d v{Eigen::Vector3d::Zero()};
};

inline void keep_face(const SimplexFace& f, std::array<Eigen::Vector3d, 4>& w, std::array<Eigen::Vector3d, 4>& a,
                      std::array<Eigen::Vector3d, 4>& b, int& n, std::array<double, 4>& lambda) {
  for (int j = 0; j < f.n; ++j) {
    const auto k = static_cast<std::size_t>(j), i = static_cast<std::size_t>(f.idx[k]);
    w[k] = w[i];
    a[k] = a[i];
    b[k] = b[i];
    lambda[k] = f.lam[k];
  }
  n = f.n;
}

// Subsets are tried by brute force over those containing the newest vertex
// (w[n-1], always in the face GJK needs): cheap for n <= 4 and robust to
// degenerate simplices.
inline bool nearest_face_by_subsets(const std::array<Eigen::Vector3d, 4>& w, int n, SimplexFace& out) {
  const int last = n - 1;
  double best = std::numeric_limits<double>::infinity();
  for (int mask = 0; mask < (1 << last); ++mask) {
    std::array<int, 4> idx{};
    int k = 0;
    for (int i = 0; i < last; ++i) {
      if (mask & (1 << i)) idx[static_cast<std::size_t>(k++)] = i;
    }
    idx[static_cast<std::size_t>(k++)] = last;
    // Affine projection of the origin: x = w_last + sum_j mu_j (w_j - w_last).
    const Eigen::Vector3d& o = w[static_cast<std::size_t>(last)];
    std::array<double, 4> lam{};
    if (k == 1) {
      lam[0] = 1.0;
    } else {
      Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3> e(3, k - 1);
      for (int j = 0; j < k - 1; ++j) e.col(j) = w[static_cast<std::size_t>(idx[static_cast<std::size_t>(j)])] - o;
      Eigen::Matrix3d g = Eigen::Matrix3d::Identity();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      const int m = k - 1;
      g.topLeftCorner(m, m) = e.transpose() * e;
      rhs.head(m) = -(e.transpose() * o);
      const double scale = g.topLeftCorner(m, m).diagonal().maxCoeff();
      double det = 0.0;
      Eigen::Vector3d mu = Eigen::Vector3d::Zero();
      if (m == 1) {
        det = g(0, 0);
        if (det > 1e-24 * scale) mu(0) = rhs(0) / g(0, 0);
      } else if (m == 2) {
        det = g(0, 0) * g(1, 1) - g(0, 1) * g(1, 0);
        if (std::abs(det) > 1e-12 * scale * scale) {
          mu(0) = (rhs(0) * g(1, 1) - g(0, 1) * rhs(1)) / det;
          mu(1) = (g(0, 0) * rhs(1) - g(1, 0) * rhs(0)) / det;
        }
      } else {
        det = g.determinant();
        if (std::abs(det) > 1e-12 * scale * scale * scale) mu = g.inverse() * rhs;
      }
      const double tol = 1e-12;
      if (!(std::abs(det) > 0.0) || !mu.allFinite()) continue;
      if (m == 1 && !(det > 1e-24 * scale)) continue;
      if (m == 2 && !(std::abs(det) > 1e-12 * scale * scale)) continue;
      if (m == 3 && !(std::abs(det) > 1e-12 * scale * scale * scale)) continue;
      double sum = 0.0;
      bool ok = true;
      for (int j = 0; j < m; ++j) {
        if (mu(j) <= tol) ok = false;
        lam[static_cast<std::size_t>(j)] = mu(j);
        sum += mu(j);
      }
      if (!ok || 1.0 - sum <= tol) continue;
      lam[static_cast<std::size_t>(m)] = 1.0 - sum;
    }
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int j = 0; j < k; ++j)
      x += lam[static_cast<std::size_t>(j)] * w[static_cast<std::size_t>(idx[static_cast<std::size_t>(j)])];
    const double d2 = x.squaredNorm();
    if (d2 < best) {
      best = d2;
      out.idx = idx;
      out.lam = lam;
      out.n = k;
      out.v = x;
    }
  }
  return std::isfinite(best);
}

// The same face by Voronoi regions (closed-form region tests on the
// segment, triangle and tetrahedron, as in Ericson's Real-Time Collision
// Detection, ch. 5), several times cheaper than trying every subset. A
// simplex too flat for the region tests to be trusted (a zero-area triangle,
// a zero-volume tetrahedron) is refused: the caller then tries the subsets.
inline bool nearest_face_by_regions(const std::array<Eigen::Vector3d, 4>& w, int n, SimplexFace& out) {
  using V = Eigen::Vector3d;
  struct Feature {
    std::array<int, 3> idx{};
    std::array<double, 3> lam{};
    int n{0};
    V x{V::Zero()};
    double d2{0.0};
  };
  auto set = [&](Feature& f, std::initializer_list<int> idx, std::initializer_list<double> lam) {
    f.n = 0;
    f.x = V::Zero();
    auto li = lam.begin();
    for (int i : idx) {
      f.idx[static_cast<std::size_t>(f.n)] = i;
      f.lam[static_cast<std::size_t>(f.n)] = *li;
      f.x += *li * w[static_cast<std::size_t>(i)];
      ++li;
      ++f.n;
    }
    f.d2 = f.x.squaredNorm();
    return true;
  };
  // Closest point of triangle (ia, ib, ic), ascending, to the origin; false
  // when degenerate. `cross` is (pb - pa) x (pc - pa), which the
  // tetrahedron's face tests have already made.
  auto triangle = [&](int ia, int ib, int ic, const V& cross, Feature& f) {
    const V& pa = w[static_cast<std::size_t>(ia)];
    const V& pb = w[static_cast<std::size_t>(ib)];
    const V& pc = w[static_cast<std::size_t>(ic)];
    const V ab = pb - pa, ac = pc - pa;
    const double scale2 = std::max(ab.squaredNorm(), ac.squaredNorm());
    if (cross.squaredNorm() <= 1e-20 * scale2 * scale2) return false;
    const double d1 = -ab.dot(pa), d2 = -ac.dot(pa);
    if (d1 <= 0.0 && d2 <= 0.0) return set(f, {ia}, {1.0});
    const double d3 = -ab.dot(pb), d4 = -ac.dot(pb);
    if (d3 >= 0.0 && d4 <= d3) return set(f, {ib}, {1.0});
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
      const double t = d1 / (d1 - d3);
      return set(f, {ia, ib}, {1.0 - t, t});
    }
    const double d5 = -ab.dot(pc), d6 = -ac.dot(pc);
    if (d6 >= 0.0 && d5 <= d6) return set(f, {ic}, {1.0});
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
      const double t = d2 / (d2 - d6);
      return set(f, {ia, ic}, {1.0 - t, t});
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
      const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
      return set(f, {ib, ic}, {1.0 - t, t});
    }
    const double den = va + vb + vc;
    if (!(den > 0.0)) return false;
    const double lv = vb / den, lw = vc / den;
    return set(f, {ia, ib, ic}, {1.0 - lv - lw, lv, lw});
  };
  auto take = [&](const Feature& f) {
    out.n = f.n;
    for (std::size_t k = 0; k < 3; ++k) {
      out.idx[k] = f.idx[k];
      out.lam[k] = f.lam[k];
    }
    out.v = f.x;
    return true;
  };
  Feature f;
  if (n == 1) {
    set(f, {0}, {1.0});
    return take(f);
  }
  if (n == 2) {
    const V ab = w[1] - w[0];
    const double den = ab.squaredNorm();
    if (!(den > 1e-24 * std::max(w[0].squaredNorm(), w[1].squaredNorm()))) return false;
    const double t = -w[0].dot(ab) / den;
    if (t <= 0.0) {
      set(f, {0}, {1.0});
    } else if (t >= 1.0) {
      set(f, {1}, {1.0});
    } else {
      set(f, {0, 1}, {1.0 - t, t});
    }
    return take(f);
  }
  if (n == 3) {
    if (!triangle(0, 1, 2, (w[1] - w[0]).cross(w[2] - w[0]), f)) return false;
    return take(f);
  }
  // Tetrahedron: the origin is outside a face when it and the opposite
  // vertex lie on different sides of the face's plane.
  static constexpr std::array<std::array<int, 4>, 4> kFaces{{{0, 1, 2, 3}, {0, 1, 3, 2}, {0, 2, 3, 1}, {1, 2, 3, 0}}};
  const double vol = (w[1] - w[0]).cross(w[2] - w[0]).dot(w[3] - w[0]);
  double scale2 = 0.0;
  for (int i = 1; i < 4; ++i) scale2 = std::max(scale2, (w[static_cast<std::size_t>(i)] - w[0]).squaredNorm());
  // |vol| > 1e-10 scale^3, squared: no square roots on every GJK iteration.
  if (!(vol * vol > 1e-20 * scale2 * scale2 * scale2)) return false;
  Feature best;
  best.d2 = std::numeric_limits<double>::infinity();
  bool outside_any = false;
  for (const auto& fc : kFaces) {
    const V& p0 = w[static_cast<std::size_t>(fc[0])];
    const V nrm = (w[static_cast<std::size_t>(fc[1])] - p0).cross(w[static_cast<std::size_t>(fc[2])] - p0);
    const double s_origin = -p0.dot(nrm);
    const double s_opposite = (w[static_cast<std::size_t>(fc[3])] - p0).dot(nrm);
    if (s_origin * s_opposite >= 0.0) continue;
    outside_any = true;
    if (!triangle(fc[0], fc[1], fc[2], nrm, f)) return false;
    if (f.d2 < best.d2) best = f;
  }
  if (!outside_any) {
    // The origin is inside: all four stay (GJK reads n == 4 as overlap).
    out.n = 4;
    out.v = V::Zero();
    return true;
  }
  return take(best);
}

// The nearest face found and kept in place: closest point v, weights in
// lambda. Each returns false, changing nothing, where its solver does.
inline bool closest_on_simplex(std::array<Eigen::Vector3d, 4>& w, std::array<Eigen::Vector3d, 4>& a,
                               std::array<Eigen::Vector3d, 4>& b, int& n, Eigen::Vector3d& v,
                               std::array<double, 4>& lambda) {
  SimplexFace f;
  if (!nearest_face_by_subsets(w, n, f)) return false;
  keep_face(f, w, a, b, n, lambda);
  v = f.v;
  return true;
}
inline bool closest_on_simplex_regions(std::array<Eigen::Vector3d, 4>& w, std::array<Eigen::Vector3d, 4>& a,
                                       std::array<Eigen::Vector3d, 4>& b, int& n, Eigen::Vector3d& v,
                                       std::array<double, 4>& lambda) {
  SimplexFace f;
  if (!nearest_face_by_regions(w, n, f)) return false;
  // Inside a tetrahedron the simplex stays whole, and its weights as they were.
  if (f.n < 4) keep_face(f, w, a, b, n, lambda);
  v = f.v;
  return true;
}

}  // namespace detail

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
      // lost in rounding (about 4% of separated runs between random
      // cylinders and triangles stopped there, up to 1.7e-7 mm short). The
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
// circles the cylinder's rim (some 7 iterations a test near contact, each
// dearer than this whole test). The points within t of the cylinder lie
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
// The search costs fourteen distances, and seven in ten of the boxes a flat
// end mill's braking sweeps ask about on the 1M relief are culled by none of
// these bounds. A caller that only asks whether the bound reaches `enough`
// gets the same answer from two closed forms first, where they settle it:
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
