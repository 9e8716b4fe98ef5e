#pragma once
// Brute-force nearest feasible point, using only the independent oracle:
// rays from the target in many directions, each marched to the first
// feasible point and bisected; the best direction is then refined by random
// local search. Slow and simple on purpose.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>

namespace telemill::test {

struct BruteResult {
  Eigen::Vector3d point{Eigen::Vector3d::Zero()};
  double distance{std::numeric_limits<double>::infinity()};
};

// feasible(q) says whether q may be the answer; the search looks within
// radius max_mm of target (pass a little more than a known feasible point's
// distance).
//
// When the answer lies on a plane z = plane_z that bounds the feasible set
// (a crease), the 3-D search meets a kinked valley and converges slowly, so
// the answer is then also searched within that plane, a 1-D problem over
// the in-plane ray direction with no kink.
inline BruteResult brute_nearest(const Eigen::Vector3d& target, double max_mm,
                                 const std::function<bool(const Eigen::Vector3d&)>& feasible, int directions = 1000,
                                 int march = 150, double plane_z = std::numeric_limits<double>::quiet_NaN()) {
  BruteResult best;
  if (feasible(target)) {
    best.point = target;
    best.distance = 0.0;
    return best;
  }
  auto along = [&](const Eigen::Vector3d& u) -> double {
    double prev = 0.0;
    for (int i = 1; i <= march; ++i) {
      const double l = max_mm * i / march;
      if (feasible(target + u * l)) {
        double lo = prev, hi = l;
        for (int k = 0; k < 45; ++k) {
          const double m = 0.5 * (lo + hi);
          if (feasible(target + u * m)) {
            hi = m;
          } else {
            lo = m;
          }
        }
        return hi;
      }
      prev = l;
    }
    return std::numeric_limits<double>::infinity();
  };
  Eigen::Vector3d best_u = Eigen::Vector3d::UnitZ();
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < directions; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / directions;
    const double rr = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * i;
    const Eigen::Vector3d u(rr * std::cos(phi), rr * std::sin(phi), z);
    const double l = along(u);
    if (l < best.distance) {
      best.distance = l;
      best_u = u;
    }
  }
  // Axis directions exactly (creases and faces are axis-aligned here).
  for (int i = 0; i < 6; ++i) {
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    u[i / 2] = (i % 2) ? -1.0 : 1.0;
    const double l = along(u);
    if (l < best.distance) {
      best.distance = l;
      best_u = u;
    }
  }
  // Local refinement: Nelder-Mead over the directions near the best one
  // (tangent-plane coordinates), restarted a few times with smaller
  // simplices. It copes with the kinked valleys that creases make.
  Eigen::Vector3d e1 = best_u.unitOrthogonal();
  Eigen::Vector3d e2 = best_u.cross(e1);
  const Eigen::Vector3d u0 = best_u;
  auto dir = [&](const Eigen::Vector2d& ab) { return Eigen::Vector3d((u0 + ab.x() * e1 + ab.y() * e2).normalized()); };
  auto cost = [&](const Eigen::Vector2d& ab) {
    const double l = along(dir(ab));
    return std::isfinite(l) ? l : 1e30;
  };
  Eigen::Vector2d x_best(0.0, 0.0);
  double f_best = best.distance;
  int restart = 0;
  for (double size : {0.05, 5e-3, 5e-4, 5e-5, 5e-6, 5e-7, 5e-5, 5e-6, 5e-7}) {
    // Each restart turns the simplex, so a narrow valley is not always met
    // at the same angle.
    const double ang = 0.7 * restart++;
    const Eigen::Vector2d a1(std::cos(ang), std::sin(ang)), a2(-std::sin(ang), std::cos(ang));
    Eigen::Vector2d v[3] = {x_best, x_best + size * a1, x_best + size * a2};
    double f[3] = {f_best, cost(v[1]), cost(v[2])};
    for (int it = 0; it < 300; ++it) {
      // order: v[0] best, v[2] worst
      for (int a = 0; a < 2; ++a) {
        for (int b = 0; b < 2 - a; ++b) {
          if (f[b] > f[b + 1]) {
            std::swap(f[b], f[b + 1]);
            std::swap(v[b], v[b + 1]);
          }
        }
      }
      if ((v[1] - v[0]).norm() + (v[2] - v[0]).norm() < 1e-12) break;
      const Eigen::Vector2d c = 0.5 * (v[0] + v[1]);
      const Eigen::Vector2d r = c + (c - v[2]);
      const double fr = cost(r);
      if (fr < f[0]) {
        const Eigen::Vector2d e = c + 2.0 * (c - v[2]);
        const double fe = cost(e);
        if (fe < fr) {
          v[2] = e;
          f[2] = fe;
        } else {
          v[2] = r;
          f[2] = fr;
        }
      } else if (fr < f[1]) {
        v[2] = r;
        f[2] = fr;
      } else {
        const Eigen::Vector2d k = c + 0.5 * (v[2] - c);
        const double fk = cost(k);
        if (fk < f[2]) {
          v[2] = k;
          f[2] = fk;
        } else {
          v[1] = v[0] + 0.5 * (v[1] - v[0]);
          v[2] = v[0] + 0.5 * (v[2] - v[0]);
          f[1] = cost(v[1]);
          f[2] = cost(v[2]);
        }
      }
    }
    for (int k = 0; k < 3; ++k) {
      if (f[k] < f_best) {
        f_best = f[k];
        x_best = v[k];
      }
    }
  }
  if (f_best < best.distance) {
    best.distance = f_best;
    best_u = dir(x_best);
  }
  best.point = target + best_u * best.distance;

  if (std::isfinite(plane_z) && std::abs(best.point.z() - plane_z) < 1e-5) {
    const Eigen::Vector3d base(target.x(), target.y(), plane_z);
    const double dz = plane_z - target.z();
    auto in_plane = [&](double phi) {
      const Eigen::Vector3d w(std::cos(phi), std::sin(phi), 0.0);
      double prev = 0.0;
      for (int i = 1; i <= 2 * march; ++i) {
        const double l = max_mm * i / (2 * march);
        if (feasible(base + w * l)) {
          double lo = prev, hi = l;
          for (int k = 0; k < 50; ++k) {
            const double m = 0.5 * (lo + hi);
            if (feasible(base + w * m)) {
              hi = m;
            } else {
              lo = m;
            }
          }
          return hi;
        }
        prev = l;
      }
      return std::numeric_limits<double>::infinity();
    };
    constexpr int kPhi = 240;
    double best_l = std::numeric_limits<double>::infinity();
    double best_phi = 0.0;
    for (int i = 0; i < kPhi; ++i) {
      const double phi = 2.0 * std::numbers::pi * i / kPhi;
      const double l = in_plane(phi);
      if (l < best_l) {
        best_l = l;
        best_phi = phi;
      }
    }
    double lo = best_phi - 2.0 * std::numbers::pi / kPhi, hi = best_phi + 2.0 * std::numbers::pi / kPhi;
    for (int it = 0; it < 80; ++it) {
      const double m1 = lo + (hi - lo) / 3.0, m2 = hi - (hi - lo) / 3.0;
      if (in_plane(m1) < in_plane(m2)) {
        hi = m2;
      } else {
        lo = m1;
      }
    }
    const double phi = 0.5 * (lo + hi);
    const double l = in_plane(phi);
    const double d = std::sqrt(dz * dz + l * l);
    if (std::isfinite(l) && d <= best.distance) {
      best.distance = d;
      best.point = base + Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0) * l;
    }
  }
  return best;
}

}  // namespace telemill::test
