// GJK distance between the tool core and triangles, against brute force and
// other algorithms: converged, early-deciding, seeded and warm-started runs.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "convex/bounds.hpp"
#include "convex/cylinder.hpp"
#include "convex/gjk.hpp"
#include "convex/tool_core.hpp"
#include "convex_testing.hpp"
#include "draw.hpp"

namespace tmm = telemill::mesh;
using namespace convex_testing;

TEST(Convex, SegmentCoreMatchesPointTriangleDistance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 300; ++i) {
    tmm::ToolCore core{{u(rng), u(rng)}, 0.0, 0.0, 0.0, 0.0};
    core.z0 = u(rng);
    core.z1 = core.z0 + std::abs(u(rng));
    const tmm::PointHull h = random_triangle(rng, u);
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
    for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = telemill::testing::draw3(u, rng) * 2.0;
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

// The Voronoi-region solver finds the closest point of random simplices:
// never farther than the subset search (which only tries faces with the
// newest vertex, as GJK needs), the same point whenever the face it finds has
// that vertex, and weights that rebuild the point. Flat simplices are
// refused (the caller then uses the subset search).
TEST(Convex, RegionSolverMatchesSubsetSearch) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  int compared = 0, refused = 0, with_newest = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    const int n = 2 + trial % 3;
    std::array<Eigen::Vector3d, 4> w, a, b;
    for (std::size_t i = 0; i < 4; ++i) w[i] = a[i] = b[i] = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      w[static_cast<std::size_t>(i)] = telemill::testing::draw3(u, rng);
      a[static_cast<std::size_t>(i)] = Eigen::Vector3d::Constant(i);
    }
    if (trial % 17 == 0 && n >= 3) w[2] = 0.5 * (w[0] + w[1]);  // flat on purpose
    auto w1 = w, a1 = a, b1 = b, w2 = w, a2 = a, b2 = b;
    int n1 = n, n2 = n;
    Eigen::Vector3d v1, v2;
    std::array<double, 4> l1{}, l2{};
    if (!tmm::detail::closest_on_simplex_regions(w1, a1, b1, n1, v1, l1)) {
      ++refused;
      continue;
    }
    ASSERT_TRUE(tmm::detail::closest_on_simplex(w2, a2, b2, n2, v2, l2));
    ++compared;
    if (n1 == 4) {  // origin inside the tetrahedron: the subset search keeps all four too
      EXPECT_EQ(n2, 4) << "trial " << trial;
      continue;
    }
    ASSERT_LE(v1.norm(), v2.norm() + 1e-9) << "trial " << trial << " n " << n;
    bool has_newest = false;
    for (int i = 0; i < n1; ++i) has_newest = has_newest || a1[static_cast<std::size_t>(i)].x() == n - 1;
    if (has_newest) {
      ASSERT_NEAR((v1 - v2).norm(), 0.0, 1e-9) << "trial " << trial << " n " << n;
      ++with_newest;
    }
    // The weights rebuild the point from the kept vertices.
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    double sum = 0.0;
    for (int i = 0; i < n1; ++i) {
      x += l1[static_cast<std::size_t>(i)] * w1[static_cast<std::size_t>(i)];
      sum += l1[static_cast<std::size_t>(i)];
      EXPECT_GE(l1[static_cast<std::size_t>(i)], -1e-12);
    }
    EXPECT_NEAR(sum, 1.0, 1e-9);
    EXPECT_NEAR((x - v1).norm(), 0.0, 1e-9);
  }
  EXPECT_GT(compared, 190000);
  EXPECT_GT(with_newest, 100000);
  EXPECT_GT(refused, 0) << "the flat simplices were not refused";
}

// The early-deciding comparison gives the converged comparison's answer, for
// thresholds just below, at and just above the distance, for segment and
// cylinder cores, triangles and swept (6-point) hulls, including hulls that
// touch or pierce the core.
TEST(Convex, DistanceBelowAgreesWithTheConvergedDistance) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  int cases = 0, near_cases = 0;
  for (int i = 0; i < 20000; ++i) {
    const bool cylinder = i % 2 == 1;
    tmm::ToolCore core{{u(rng), u(rng)}, u(rng), 0.0, cylinder ? 0.3 + std::abs(u(rng)) / 3.0 : 0.0, 0.0};
    core.z1 = core.z0 + 0.5 + std::abs(u(rng));
    tmm::PointHull h;
    h.n = i % 3 == 0 ? 6 : 3;
    for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = telemill::testing::draw3(u, rng) * 2.0;
    const Eigen::Vector3d move = telemill::testing::draw3(u, rng);
    for (int k = 3; k < h.n; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
    const double dist = tmm::gjk_distance(core, h).distance;
    for (const double thr :
         {dist * (1.0 - 1e-3), dist - 1e-6, dist + 1e-6, dist * (1.0 + 1e-3) + 1e-9, 0.5, 1.0, 2.0}) {
      if (!(thr > 0.0)) continue;
      ++cases;
      if (std::abs(thr - dist) < 1e-3) ++near_cases;
      ASSERT_EQ(tmm::gjk_distance_below(core, h, thr), dist < thr)
          << "case " << i << " distance " << dist << " threshold " << thr;
    }
  }
  EXPECT_GT(cases, 100000);
  EXPECT_GT(near_cases, 40000);
  // A non-positive threshold is never above a distance.
  tmm::ToolCore core{{0.0, 0.0}, 0.0, 1.0, 0.5, 0.0};
  tmm::PointHull h;
  h.n = 3;
  h.p[0] = Eigen::Vector3d(0, 0, 0.5);
  h.p[1] = Eigen::Vector3d(0.1, 0, 0.5);
  h.p[2] = Eigen::Vector3d(0, 0.1, 0.5);
  EXPECT_FALSE(tmm::gjk_distance_below(core, h, 0.0));
  EXPECT_TRUE(tmm::gjk_distance_below(core, h, 1e-12));
}

// A run started from a direction gives the cold run's answer, whatever the
// direction: the exact separation, the one a run left for the core a little
// away, or a random one; for thresholds around the distance, for segment and
// cylinder cores, triangles and swept hulls, touching and piercing ones
// included. Many of the near directions settle the question by their plane
// alone (the run hands the seed back unchanged then), or the test would
// not show that path.
TEST(Convex, SeededDistanceBelowAgreesWithTheColdOne) {
  std::mt19937 rng(37);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int cases = 0, settled_by_seed = 0;
  for (int i = 0; i < 20000; ++i) {
    tmm::ToolCore core = random_core(rng, u, r01, i % 2 == 1);
    tmm::PointHull h = random_triangle(rng, u);
    if (i % 3 == 0) {
      h.n = 6;
      const Eigen::Vector3d move = 0.5 * telemill::testing::draw3(u, rng);
      for (int k = 3; k < 6; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
    }
    const tmm::GjkResult exact = tmm::gjk_distance(core, h);
    // The direction a run leaves for the core moved by up to 0.05 mm.
    tmm::ToolCore moved = core;
    moved.axis_xy += 0.05 * telemill::testing::draw2(u, rng) / 3.0;
    Eigen::Vector3d left = Eigen::Vector3d::Zero();
    tmm::gjk_distance_below(moved, h, 10.0, &left);
    const double dist = exact.distance;
    for (const double thr : {dist * (1.0 - 1e-3), dist - 1e-6, dist + 1e-6, dist * 0.5, dist * 2.0 + 1e-9, 1e-12}) {
      if (!(thr > 0.0)) continue;
      const bool cold = tmm::gjk_distance_below(core, h, thr);
      for (const Eigen::Vector3d& seed :
           {Eigen::Vector3d(exact.separation), left, Eigen::Vector3d(telemill::testing::draw3(u, rng))}) {
        Eigen::Vector3d dir = seed;
        ASSERT_EQ(tmm::gjk_distance_below(core, h, thr, &dir), cold)
            << "case " << i << " distance " << dist << " threshold " << thr << " seed " << seed.transpose();
        ++cases;
        if (seed.squaredNorm() > 0.0 && dir == Eigen::Vector3d(seed.normalized())) ++settled_by_seed;
      }
    }
  }
  EXPECT_GT(cases, 300000);
  EXPECT_GT(settled_by_seed, 50000);
}

// GJK on a cylinder core gets within 5e-8 mm of the distance on these runs:
// where the simplex of crowded rim points makes no progress in rounding, it
// goes on from the segment to the new support point. Without that, 4% of
// these runs stopped early, the worst 1.7e-7 mm short. (Rarer stalls remain
// on other inputs; see docs/mesh.md.)
TEST(Convex, CylinderDistanceConvergesPastCrowdedRimPoints) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int cases = 0, over_1nm = 0;
  double worst = 0.0;
  for (int i = 0; i < 1500; ++i) {
    const tmm::ToolCore core = random_core(rng, u, r01, true);
    const tmm::PointHull h = random_triangle(rng, u);
    const double dist = tmm::gjk_distance(core, h).distance;
    if (dist < 1e-6) continue;
    const double ref = ternary_distance(core, h.p[0], h.p[1], h.p[2]);
    ++cases;
    over_1nm += std::abs(dist - ref) > 1e-9;
    worst = std::max(worst, std::abs(dist - ref));
    ASSERT_NEAR(dist, ref, 5e-8) << "case " << i << " radius " << core.a;
  }
  std::printf("cylinder GJK: %d separated cases, %d off by more than 1e-9 mm, worst %.3g mm\n", cases, over_1nm, worst);
  EXPECT_GT(cases, 1000);
}

// A run warm-started from the last run's simplex gives the cold run's
// distance, as the core moves past one triangle in small steps (what the
// first-contact search does), in large jumps, and through the triangle.
TEST(Convex, WarmStartedDistanceAgreesWithTheColdOne) {
  std::mt19937 rng(37);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int runs = 0, touching = 0;
  double worst = 0.0;
  for (int trial = 0; trial < 4000; ++trial) {
    tmm::ToolCore core = random_core(rng, u, r01, trial % 2 != 0);
    const tmm::PointHull h = random_triangle(rng, u);
    // Small steps for three trials in four, jumps of up to 3 mm otherwise;
    // the core heads for the triangle's centroid, so many series end in
    // contact.
    const double step = trial % 4 == 3 ? 1.0 : 0.02;
    const Eigen::Vector3d aim = (h.p[0] + h.p[1] + h.p[2]) / 3.0 - core.reference();
    tmm::GjkSimplex warm;
    for (int k = 0; k < 40; ++k) {
      const tmm::GjkResult w = tmm::gjk_distance_near(core, h, warm, 0.0, 0.0);  // no slack: converged
      const tmm::GjkResult c = tmm::gjk_distance(core, h);
      ++runs;
      touching += c.distance == 0.0;
      // On a cylinder's rim GJK can stop short of its tolerance (a new
      // support point that makes no progress, in rounding) by up to a few
      // 1e-7 mm, cold or warm alike, so the two are held to 1e-6 mm of each
      // other. The warm run's closest points must be points of the core and
      // of the triangle, at its distance: a simplex that kept core points
      // from before the move would not be.
      worst = std::max(worst, std::abs(w.distance - c.distance));
      ASSERT_NEAR(w.distance, c.distance, 1e-6) << "trial " << trial << " step " << k;
      if (w.distance > 0.0) {
        ASSERT_LT(point_core(core, w.on_core), 1e-9) << "trial " << trial << " step " << k;
        ASSERT_LT((closest_on_triangle(w.on_hull, h.p[0], h.p[1], h.p[2]) - w.on_hull).norm(), 1e-9);
        ASSERT_NEAR((w.on_core - w.on_hull).norm(), w.distance, 1e-9);
      }
      const Eigen::Vector3d jitter = telemill::testing::draw3(u, rng) * (step / 6.0);
      const Eigen::Vector3d move = aim * (step / std::max(aim.norm(), 1e-9)) + jitter;
      core.axis_xy += move.head<2>();
      core.z0 += move.z();
      core.z1 += move.z();
    }
  }
  std::printf("warm start: %d runs, %d touching; worst difference to the cold run %.3g mm\n", runs, touching, worst);
  EXPECT_GT(touching, 5000);
  EXPECT_LT(touching, runs / 2);
}
