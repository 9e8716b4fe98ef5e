// GJK distance between the tool core and triangles, against brute force.
#include <gtest/gtest.h>

#include <random>

#include "telemill/mesh/convex.hpp"

namespace tmm = telemill::mesh;

namespace {

// Brute-force distance: dense sampling of both sets refined by the
// closest-point projections is too slow; instead sample the core densely and
// use the exact point-triangle distance (Ericson's region test), which is a
// different algorithm from GJK.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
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

double brute_distance(const tmm::ToolCore& core, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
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

}  // namespace

TEST(Convex, SegmentCoreMatchesPointTriangleDistance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 300; ++i) {
    tmm::ToolCore core{{u(rng), u(rng)}, 0.0, 0.0, 0.0, 0.0};
    core.z0 = u(rng);
    core.z1 = core.z0 + std::abs(u(rng));
    tmm::PointHull h;
    h.n = 3;
    for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = Eigen::Vector3d(u(rng), u(rng), u(rng));
    const auto g = tmm::gjk_distance(core, h);
    const double ref = brute_distance(core, h.p[0], h.p[1], h.p[2]);
    // The sampled reference is an upper bound, close to the truth.
    EXPECT_LE(g.distance, ref + 1e-9) << i;
    EXPECT_GE(g.distance, ref - 0.06) << i;
    if (g.distance > 1e-6) {
      EXPECT_NEAR((g.on_core - g.on_hull).norm(), g.distance, 1e-7);
    }
  }
}

TEST(Convex, CylinderCoreMatchesSampledDistance) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 150; ++i) {
    tmm::ToolCore core{{u(rng), u(rng)}, 0.0, 0.0, 0.5 + std::abs(u(rng)) / 3.0, 0.0};
    core.z0 = u(rng);
    core.z1 = core.z0 + 0.5 + std::abs(u(rng));
    tmm::PointHull h;
    h.n = 3;
    for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 2.0;
    const auto g = tmm::gjk_distance(core, h);
    const double ref = brute_distance(core, h.p[0], h.p[1], h.p[2]);
    EXPECT_LE(g.distance, ref + 1e-9) << i;
    EXPECT_GE(g.distance, ref - 0.08) << i;
  }
}

TEST(Convex, TouchingAndPiercing) {
  tmm::ToolCore flat{{0.0, 0.0}, 1.0, 5.0, 1.0, 0.0};
  tmm::PointHull h;
  h.n = 3;
  h.p = {Eigen::Vector3d(-5, -5, 0.5), Eigen::Vector3d(5, -5, 0.5), Eigen::Vector3d(0, 5, 0.5), {}, {}, {}};
  EXPECT_NEAR(tmm::gjk_distance(flat, h).distance, 0.5, 1e-9);
  for (auto& p : h.p) p.z() = 1.0;
  EXPECT_NEAR(tmm::gjk_distance(flat, h).distance, 0.0, 1e-9);
  for (auto& p : h.p) p.z() = 3.0;
  EXPECT_EQ(tmm::gjk_distance(flat, h).distance, 0.0);
  // A vertical triangle beside the cylinder, 0.25 from its side.
  h.p = {Eigen::Vector3d(1.25, -1, 0), Eigen::Vector3d(1.25, 1, 0), Eigen::Vector3d(1.25, 0, 9), {}, {}, {}};
  EXPECT_NEAR(tmm::gjk_distance(flat, h).distance, 0.25, 1e-8);
}
