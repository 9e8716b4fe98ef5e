#pragma once
// Exact distance between the tool and a triangle (or the hull of a triangle
// swept along a move), by GJK on support functions. Pure math, header only so
// the BVH traversal inlines it; no allocation.
//
// Every tool of a 3-axis machine is a vertical "core" cylinder grown by a
// ball: ball end mill = vertical segment + ball(r); flat end mill = cylinder
// of radius r, no ball; bull-nose = cylinder of radius r - rc + ball(rc).
// So one support function serves all three, and distances are exact for all
// three (within the GJK tolerance, 1e-9 mm).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>

namespace telemill::mesh {

// Vertical cylinder with axis through (x, y), from z0 to z1, radius `a`
// (0 for a segment), grown by `margin` in every direction.
struct ToolCore {
  Eigen::Vector2d axis_xy{0.0, 0.0};
  double z0{0.0}, z1{0.0};
  double a{0.0};
  double margin{0.0};

  Eigen::Vector3d support(const Eigen::Vector3d& d) const {
    Eigen::Vector3d s(axis_xy.x(), axis_xy.y(), d.z() >= 0.0 ? z1 : z0);
    const double h = std::hypot(d.x(), d.y());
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

struct GjkResult {
  double distance{0.0};       // between the core and the hull (margin not subtracted)
  Eigen::Vector3d on_core{};  // closest points (meaningful when distance > 0)
  Eigen::Vector3d on_hull{};
  Eigen::Vector3d separation{};  // on_core - on_hull, from the simplex itself (the contact normal's direction)
};

namespace detail {

// Closest point to the origin of the simplex w[0..n), keeping only the
// vertices of the face that contains it (the newest vertex, w[n-1], is always
// in it). Subsets are tried by brute force over those containing the newest
// vertex: cheap for n <= 4 and robust to degenerate simplices.
inline bool closest_on_simplex(std::array<Eigen::Vector3d, 4>& w, std::array<Eigen::Vector3d, 4>& a,
                               std::array<Eigen::Vector3d, 4>& b, int& n, Eigen::Vector3d& v,
                               std::array<double, 4>& lambda) {
  const int last = n - 1;
  double best = std::numeric_limits<double>::infinity();
  int best_mask = 0;
  std::array<double, 4> best_lambda{};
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
      best_mask = mask | (1 << last);
      int jj = 0;
      best_lambda = {};
      for (int i = 0; i < n; ++i) {
        if (best_mask & (1 << i)) best_lambda[static_cast<std::size_t>(i)] = lam[static_cast<std::size_t>(jj++)];
      }
      v = x;
    }
  }
  if (!std::isfinite(best)) return false;
  int k = 0;
  for (int i = 0; i < n; ++i) {
    if (best_mask & (1 << i)) {
      w[static_cast<std::size_t>(k)] = w[static_cast<std::size_t>(i)];
      a[static_cast<std::size_t>(k)] = a[static_cast<std::size_t>(i)];
      b[static_cast<std::size_t>(k)] = b[static_cast<std::size_t>(i)];
      lambda[static_cast<std::size_t>(k)] = best_lambda[static_cast<std::size_t>(i)];
      ++k;
    }
  }
  n = k;
  return true;
}

}  // namespace detail

// Distance between the core (without its margin) and the hull. Returns 0 when
// they intersect. Accurate to `tol_mm`.
inline GjkResult gjk_distance(const ToolCore& core, const PointHull& hull, double tol_mm = 1e-9) {
  std::array<Eigen::Vector3d, 4> w, a, b;
  std::array<double, 4> lambda{1.0, 0.0, 0.0, 0.0};
  int n = 1;
  a[0] = core.support(Eigen::Vector3d(hull.p[0].x() - core.axis_xy.x(), hull.p[0].y() - core.axis_xy.y(), 0.0) +
                      Eigen::Vector3d(0, 0, hull.p[0].z() - 0.5 * (core.z0 + core.z1)));
  b[0] = hull.p[0];
  w[0] = a[0] - b[0];
  Eigen::Vector3d v = w[0];
  GjkResult r;
  for (int iter = 0; iter < 64; ++iter) {
    const double vv = v.squaredNorm();
    if (vv < 1e-24) {
      r.distance = 0.0;
      return r;
    }
    const Eigen::Vector3d d = -v;
    const Eigen::Vector3d sa = core.support(d);
    const Eigen::Vector3d sb = hull.support(v);
    const Eigen::Vector3d ww = sa - sb;
    // |v| - (v.w)/|v| bounds the error of |v| as the distance.
    const double vn = std::sqrt(vv);
    if (vn - v.dot(ww) / vn <= tol_mm) break;
    bool dup = false;
    for (int i = 0; i < n; ++i) {
      if ((w[static_cast<std::size_t>(i)] - ww).squaredNorm() < 1e-28) dup = true;
    }
    if (dup || n == 4) break;
    // Keep the current simplex: if the new one makes no progress, the
    // closest points must come from the simplex that produced v.
    const auto w0 = w, a0 = a, b0 = b;
    const auto lambda0 = lambda;
    const int n0 = n;
    w[static_cast<std::size_t>(n)] = ww;
    a[static_cast<std::size_t>(n)] = sa;
    b[static_cast<std::size_t>(n)] = sb;
    ++n;
    Eigen::Vector3d nv;
    const bool ok = detail::closest_on_simplex(w, a, b, n, nv, lambda);
    if (ok && n == 4) {
      // The origin is inside the tetrahedron.
      r.distance = 0.0;
      return r;
    }
    if (!ok || nv.squaredNorm() >= vv) {  // no progress: numerically converged
      w = w0;
      a = a0;
      b = b0;
      lambda = lambda0;
      n = n0;
      break;
    }
    v = nv;
  }
  r.distance = v.norm();
  r.separation = v;
  r.on_core.setZero();
  r.on_hull.setZero();
  for (int i = 0; i < n; ++i) {
    r.on_core += lambda[static_cast<std::size_t>(i)] * a[static_cast<std::size_t>(i)];
    r.on_hull += lambda[static_cast<std::size_t>(i)] * b[static_cast<std::size_t>(i)];
  }
  return r;
}

}  // namespace telemill::mesh
