#pragma once
// The nearest face of a GJK simplex to the origin, two ways: by Voronoi
// regions (cheap) and by trying every subset (robust where the regions'
// tests cannot be trusted).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace telemill::mesh {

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

}  // namespace telemill::mesh
