#pragma once
// Reference computations and random inputs for the tests of the convex
// code: distances by other algorithms than GJK (brute force, ternary
// searches), random cores and triangles.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>

#include "convex/tool_core.hpp"
#include "draw.hpp"

namespace convex_testing {

namespace tmm = telemill::mesh;

// Brute-force distance: dense sampling of both sets refined by the
// closest-point projections is too slow; instead sample the core densely and
// use the exact point-triangle distance (Ericson's region test), which is a
// different algorithm from GJK.
inline Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

inline double brute_distance(const tmm::ToolCore& core, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  double best = 1e300;
  const int nz = 60, nr = core.a > 0 ? 12 : 1, nphi = core.a > 0 ? 90 : 1;
  for (int iz = 0; iz <= nz; ++iz) {
    const double z = core.z0 + (core.z1 - core.z0) * iz / nz;
    for (int ir = 0; ir <= nr; ++ir) {
      const double rr = core.a * ir / nr;
      for (int ip = 0; ip < nphi; ++ip) {
        const double ph = 2 * M_PI * ip / nphi;
        const Eigen::Vector3d p(core.axis_xy.x() + rr * std::cos(ph), core.axis_xy.y() + rr * std::sin(ph), z);
        best = std::min(best, (closest_on_triangle(p, a, b, c) - p).norm());
      }
    }
  }
  return best;
}

// Distance from a point to the core (a solid cylinder or a segment).
inline double point_core(const tmm::ToolCore& c, const Eigen::Vector3d& p) {
  const double rad = std::max(0.0, std::hypot(p.x() - c.axis_xy.x(), p.y() - c.axis_xy.y()) - c.a);
  const double vz = std::max({0.0, c.z0 - p.z(), p.z() - c.z1});
  return std::hypot(rad, vz);
}
// A triangle with its corners drawn from u in each coordinate.
template <typename Rng>
tmm::PointHull random_triangle(Rng& rng, std::uniform_real_distribution<double>& u) {
  tmm::PointHull h;
  h.n = 3;
  for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = telemill::testing::draw3(u, rng);
  return h;
}

// A random core, a segment or a cylinder, up to 3 mm tall; the margin is
// left to the test.
template <typename Rng>
tmm::ToolCore random_core(Rng& rng, std::uniform_real_distribution<double>& u,
                          std::uniform_real_distribution<double>& r01, bool cylinder) {
  tmm::ToolCore core;
  core.axis_xy = telemill::testing::draw2(u, rng);
  core.z0 = u(rng);
  core.z1 = core.z0 + 3.0 * r01(rng);
  core.a = cylinder ? 2.0 * r01(rng) : 0.0;
  return core;
}

// A cylinder core whose radius is at least 0.01 mm.
template <typename Rng>
tmm::ToolCore random_cylinder(Rng& rng, std::uniform_real_distribution<double>& u,
                              std::uniform_real_distribution<double>& r01) {
  tmm::ToolCore core = random_core(rng, u, r01, true);
  core.a += 0.01;
  return core;
}

// The distance from a cylinder core to a triangle, by nested ternary
// searches over the triangle's barycentric coordinates: the distance from
// a point to the core is convex, so each search converges, and nothing of
// GJK is shared.
inline double ternary_distance(const tmm::ToolCore& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& cc) {
  auto f = [&](double s, double t) { return point_core(c, a + s * (b - a) + t * (cc - a)); };
  auto minimise = [](double hi, auto&& g) {
    double lo = 0.0;
    for (int i = 0; i < 64; ++i) {
      const double m1 = lo + (hi - lo) / 3.0, m2 = hi - (hi - lo) / 3.0;
      if (g(m1) < g(m2)) {
        hi = m2;
      } else {
        lo = m1;
      }
    }
    return g(0.5 * (lo + hi));
  };
  return minimise(1.0, [&](double s) { return minimise(1.0 - s, [&](double t) { return f(s, t); }); });
}

// A unit vector: straight up or down, level, or oblique, in turn, so the
// cylinder's bottom, side and rim each get their share.
template <typename Rng>
inline Eigen::Vector3d draw_normal(Rng& rng, int kind) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Vector3d n = telemill::testing::draw3(g, rng);
  if (kind == 0) n = Eigen::Vector3d(0.0, 0.0, n.z() < 0.0 ? -1.0 : 1.0);
  if (kind == 1) n.z() = 0.0;
  return n.normalized();
}

}  // namespace convex_testing
