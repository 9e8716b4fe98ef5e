// A flat end mill's tests and distances in closed form (cylinder_within,
// cylinder_triangle_distance), against known gaps and against GJK.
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

// Against hulls whose distance from the cylinder is known exactly: a big
// triangle in a plane that keeps gap g from the cylinder, holding the foot
// of the cylinder's nearest point, and its sweep by a move that does not
// bring it nearer. A "no" for a threshold above g, or a "yes" for one below,
// is wrong; "undecided" (left to GJK) is allowed only around the rims.
TEST(Convex, CylinderWithinMatchesKnownGaps) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int yes = 0, no = 0, undecided = 0, undecided_off_rim = 0;
  for (int i = 0; i < 300000; ++i) {
    tmm::ToolCore core = random_core(rng, u, r01, true);
    core.a = 0.05 + core.a;
    const int kind = i % 3;
    const Eigen::Vector3d n = draw_normal(rng, kind);  // from the hull toward the core
    const double g = std::pow(10.0, -10.0 + 10.0 * r01(rng));
    const Eigen::Vector3d foot = core.support(-n) - g * n;
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    const double radius = 0.05 + 3.0 * r01(rng), turn = 6.3 * r01(rng);
    tmm::PointHull h;
    h.n = 3;
    for (int k = 0; k < 3; ++k) {
      const double ang = turn + 2.0 * M_PI * k / 3.0;
      h.p[static_cast<std::size_t>(k)] = foot + radius * (std::cos(ang) * e1 + std::sin(ang) * e2);
    }
    if (i % 2 == 1) {
      Eigen::Vector3d move = telemill::testing::draw3(u, rng);
      if (i % 4 == 1) move -= move.dot(n) * n;  // along the plane
      if (move.dot(n) < 0.0) move = -move;      // the copy, at p - move, lies beyond the plane
      for (int k = 3; k < 6; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
      h.n = 6;
      h.prism = true;
    }
    for (const double t : {g * (1.0 + 1e-6) + 1e-12, g * (1.0 - 1e-6) - 1e-12}) {
      if (!(t > 0.0)) continue;
      const tmm::Verdict v = tmm::cylinder_within(core, h, t);
      ASSERT_FALSE(v == tmm::Verdict::no && t > g) << "case " << i << " gap " << g << " threshold " << t;
      ASSERT_FALSE(v == tmm::Verdict::yes && t < g) << "case " << i << " gap " << g << " threshold " << t;
      yes += v == tmm::Verdict::yes;
      no += v == tmm::Verdict::no;
      undecided += v == tmm::Verdict::undecided;
      undecided_off_rim += v == tmm::Verdict::undecided && kind != 2;
    }
  }
  std::printf("cylinder_within on known gaps: %d yes, %d no, %d undecided (%d off the rims)\n", yes, no, undecided,
              undecided_off_rim);
  EXPECT_GT(yes, 150000);
  EXPECT_GT(no, 150000);
  EXPECT_EQ(undecided_off_rim, 0);
}

// Against GJK on random cores, triangles and sweeps, at thresholds near
// their distance and far from it. GJK's distance is a distance between two
// points of the sets, never below the true one: a "no" where it is below
// the threshold is wrong. A "yes" is checked against it as far as its own
// accuracy allows (some 1e-7 mm at worst on a rim, CylinderDistance-
// ConvergesPastCrowdedRimPoints). The sweep's nine pairs give what all
// fifteen give, moves along an edge included.
TEST(Convex, CylinderWithinAgreesWithGjk) {
  std::mt19937 rng(47);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int yes = 0, no = 0, undecided = 0, yes_beyond_1e9 = 0, pairs_compared = 0, small_clear = 0,
      small_clear_undecided = 0;
  for (int i = 0; i < 200000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    tmm::PointHull h = random_triangle(rng, u);
    if (i % 16 == 5 || i % 16 == 6) h.p[2] = Eigen::Vector3d(h.p[0].x(), h.p[0].y(), h.p[2].z());  // upright
    if (i % 16 == 7 || i % 16 == 8) h.p[1].z() = h.p[2].z() = h.p[0].z() = core.z0;  // level with the bottom
    if (i % 2 == 1) {
      Eigen::Vector3d move = telemill::testing::draw3(u, rng);
      if (i % 8 == 1) move = (0.3 + 2.0 * r01(rng)) * (h.p[1] - h.p[0]);  // along an edge
      if (i % 8 == 3) move.z() = 0.0;
      for (int k = 3; k < 6; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
      h.n = 6;
      h.prism = true;
    }
    const double dist = tmm::gjk_distance(core, h, 1e-12).distance;
    for (const double t :
         {dist * (1.0 - 1e-3), dist - 1e-6, dist + 1e-6, dist * (1.0 + 1e-3) + 1e-9, 1e-12, 1e-9, 3e-5, 0.5, 2.0}) {
      if (!(t > 0.0)) continue;
      const tmm::Verdict v = tmm::cylinder_within(core, h, t);
      ASSERT_FALSE(v == tmm::Verdict::no && dist < t - 1e-12)
          << "case " << i << " distance " << dist << " threshold " << t;
      if (v == tmm::Verdict::yes) {
        ASSERT_LT(dist, t + 1e-6) << "case " << i << " threshold " << t;
        yes_beyond_1e9 += dist >= t + 1e-9;
      }
      yes += v == tmm::Verdict::yes;
      no += v == tmm::Verdict::no;
      undecided += v == tmm::Verdict::undecided;
      // The stencil's thresholds are all below 1e-4 mm: there the rims'
      // corners are that small, and only a hull within them is undecided.
      if (t < 1e-4 && std::abs(dist - t) > 1e-4) {
        ++small_clear;
        small_clear_undecided += v == tmm::Verdict::undecided;
      }
      if (h.prism && std::abs(t - dist) > 1e-9 && v != tmm::Verdict::undecided) {
        tmm::PointHull all = h;
        all.prism = false;
        const tmm::Verdict w = tmm::cylinder_within(core, all, t);
        if (w != tmm::Verdict::undecided) {
          ASSERT_EQ(v, w) << "case " << i << " distance " << dist << " threshold " << t;
          ++pairs_compared;
        }
      }
    }
  }
  std::printf(
      "cylinder_within against GJK: %d yes (%d more than 1e-9 mm past the threshold by GJK), %d no, %d undecided "
      "(%d of %d at a threshold below 1e-4 mm, 1e-4 mm or more from the distance)\n",
      yes, yes_beyond_1e9, no, undecided, small_clear_undecided, small_clear);
  EXPECT_GT(yes, 400000);
  EXPECT_GT(no, 600000);
  EXPECT_GT(small_clear, 400000);
  EXPECT_EQ(small_clear_undecided, 0);
  EXPECT_LT(yes_beyond_1e9, yes / 1000);
  EXPECT_GT(pairs_compared, 250000);
  // What it leaves to GJK: a core with a margin, a non-positive threshold.
  tmm::ToolCore ball_core{{0.0, 0.0}, 0.0, 1.0, 0.0, 0.5};
  tmm::PointHull h = random_triangle(rng, u);
  EXPECT_EQ(tmm::cylinder_within(ball_core, h, 1e-12), tmm::Verdict::undecided);
  ball_core.a = 0.5;
  EXPECT_EQ(tmm::cylinder_within(ball_core, h, 1e-12), tmm::Verdict::undecided);
  ball_core.margin = 0.0;
  EXPECT_EQ(tmm::cylinder_within(ball_core, h, 0.0), tmm::Verdict::undecided);
}

// cylinder_triangle_distance() against GJK converged to 1e-12 mm, over
// random cylinders and triangles (upright and level ones among them, and
// triangles whose edges pass close by a rim): wherever it answers, the same
// distance, and the direction GJK separates along. It declines only near
// contact.
TEST(Convex, CylinderTriangleDistanceAgreesWithGjk) {
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int answered = 0, on_face = 0, declined_clear = 0, clear = 0, gjk_above = 0, gjk_far_above = 0;
  for (int i = 0; i < 300000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    tmm::PointHull h = random_triangle(rng, u);
    if (i % 16 == 5) h.p[2] = Eigen::Vector3d(h.p[0].x(), h.p[0].y(), h.p[2].z());     // upright
    if (i % 16 == 7) h.p[1].z() = h.p[2].z() = h.p[0].z() = core.z0 - 0.1 * r01(rng);  // level, below
    if (i % 16 == 9) {
      // An edge through a point just off the bottom rim.
      const double ang = 6.283185307179586 * r01(rng);
      const Eigen::Vector3d rim(core.axis_xy.x() + core.a * std::cos(ang), core.axis_xy.y() + core.a * std::sin(ang),
                                core.z0);
      const Eigen::Vector3d off = rim + 1e-3 * r01(rng) * telemill::testing::draw3(u, rng).normalized();
      const Eigen::Vector3d dir = telemill::testing::draw3(u, rng).normalized();
      h.p[0] = off - r01(rng) * dir;
      h.p[1] = off + r01(rng) * dir;
    }
    const Eigen::Vector3d cross = (h.p[1] - h.p[0]).cross(h.p[2] - h.p[0]);
    if (!(cross.norm() > 1e-9)) continue;
    const tmm::GjkResult g = tmm::gjk_distance(core, h, 1e-12);
    double f = -1.0;
    Eigen::Vector3d n;
    const Eigen::Vector3d nu = cross.normalized();
    const bool ok = tmm::cylinder_triangle_distance(core, h.p[0], h.p[1], h.p[2], nu, f, n);
    if (g.distance > 1e-4) {
      ++clear;
      declined_clear += !ok;
    }
    if (!ok) continue;
    ++answered;
    on_face += std::abs(std::abs(n.dot(nu)) - 1.0) < 1e-15;
    // GJK's distance is a distance between points of the two: never below
    // the true one, and short of converging on a rim by up to some 1e-8.
    ASSERT_LE(f, g.distance + 1e-12 + 1e-12 * g.distance) << "case " << i;
    // Nor above the lower bound its separating plane gives, where it ends
    // with one (some 1e-7 mm below, where it stalled on a rim).
    if (g.lower > 0.0) {
      ASSERT_GE(f, g.lower - 1e-12) << "case " << i;
    }
    gjk_far_above += f < g.distance - 1e-7;
    gjk_above += f < g.distance - 1e-9;
    ASSERT_NEAR(n.norm(), 1.0, 1e-12) << "case " << i;
    if (g.distance > 1e-3) {
      ASSERT_GT(n.dot(g.separation.normalized()), 1.0 - 1e-6) << "case " << i;
    }
  }
  std::printf(
      "cylinder_triangle_distance answered %d (%d on the face; GJK more than 1e-9 mm above it in %d, 1e-7 mm in %d); "
      "declined %d of %d 1e-4 mm or more away\n",
      answered, on_face, gjk_above, gjk_far_above, declined_clear, clear);
  // GJK stops short on a rim now and then (0.4% of these, by up to 1e-7 mm).
  EXPECT_LT(gjk_above, answered / 100);
  EXPECT_LT(gjk_far_above, answered / 10000);
  EXPECT_GT(answered, 100000);
  EXPECT_GT(on_face, 5000);
  EXPECT_EQ(declined_clear, 0);
}

// Known gaps: a big facet around the foot of the cylinder's support, at a
// gap g off its plane (the plane's distance); a level edge off the bottom
// rim, in the plane whose normal points at the rim (the foot on the edge);
// and a facet beside the side whose plane holds the axis, so that the plane
// cuts the cylinder (its corner nearest).
TEST(Convex, CylinderTriangleDistanceMatchesKnownGaps) {
  std::mt19937 rng(59);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  for (int i = 0; i < 100000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    Eigen::Vector3d n = telemill::testing::draw3(u, rng).normalized();
    if (i % 8 == 0) n = Eigen::Vector3d::UnitZ();
    if (i % 8 == 1) n = Eigen::Vector3d(n.x(), n.y(), 0.0).normalized();
    const double hxy = std::hypot(n.x(), n.y());
    Eigen::Vector3d s(core.axis_xy.x(), core.axis_xy.y(),
                      n.z() > 0.0 ? core.z0 : (n.z() < 0.0 ? core.z1 : 0.5 * (core.z0 + core.z1)));
    if (hxy > 0.0) s.head<2>() -= core.a * n.head<2>() / hxy;
    const double g = std::pow(10.0, -6.0 + 6.0 * r01(rng));
    const Eigen::Vector3d foot = s - g * n;
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    std::array<Eigen::Vector3d, 3> p{foot + 9.0 * e1, foot - 4.5 * e1 + 8.0 * e2, foot - 4.5 * e1 - 8.0 * e2};
    if (i % 2 == 1) std::swap(p[1], p[2]);
    double f = -1.0;
    Eigen::Vector3d got;
    const Eigen::Vector3d given = i % 4 < 2 ? n : Eigen::Vector3d(-n);
    ASSERT_TRUE(tmm::cylinder_triangle_distance(core, p[0], p[1], p[2], given, f, got)) << "case " << i;
    ASSERT_NEAR(f, g, 1e-12 + 1e-9 * g) << "case " << i;
    ASSERT_GT(got.dot(n), 1.0 - 1e-12) << "case " << i;
  }
  // A level edge just off the bottom rim, square to the radius there, in
  // the plane whose normal points from it to the rim: the rim's nearest
  // point to that plane is its foot on the edge, so the gap is exact.
  for (int i = 0; i < 20000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    const double ang = 6.283185307179586 * r01(rng), g = std::pow(10.0, -6.0 + 6.0 * r01(rng));
    const Eigen::Vector3d radial(std::cos(ang), std::sin(ang), 0.0), along(-std::sin(ang), std::cos(ang), 0.0);
    const Eigen::Vector3d rim(core.axis_xy.x() + core.a * radial.x(), core.axis_xy.y() + core.a * radial.y(), core.z0);
    // Outside the radius by 0.3 g, below the bottom by 0.4 g: 0.5 g away.
    const Eigen::Vector3d at = rim + 0.3 * g * radial - 0.4 * g * Eigen::Vector3d::UnitZ();
    // In that plane, the triangle reaching outward and up from the edge.
    const Eigen::Vector3d out = 0.8 * radial + 0.6 * Eigen::Vector3d::UnitZ();
    const std::array<Eigen::Vector3d, 3> p{at - along, at + along, at + out};
    const Eigen::Vector3d nu = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
    double f = -1.0;
    Eigen::Vector3d got;
    if (!tmm::cylinder_triangle_distance(core, p[0], p[1], p[2], nu, f, got)) {
      ASSERT_LT(0.5 * g, 2e-7) << "case " << i;  // declined only near its floor
      continue;
    }
    ASSERT_NEAR(f, 0.5 * g, 1e-12 + 1e-9 * g) << "case " << i;
    ASSERT_GT(got.dot(-0.6 * radial + 0.8 * Eigen::Vector3d::UnitZ()), 1.0 - 1e-6) << "case " << i;
  }
  // A triangle beside the side whose plane holds the axis (so the plane
  // cuts the cylinder): it reaches out radially from a corner g off the
  // side, which is the nearest point.
  for (int i = 0; i < 20000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    core.z1 = core.z0 + 0.1 + 3.0 * r01(rng);
    const double ang = 6.283185307179586 * r01(rng), g = std::pow(10.0, -6.0 + 6.0 * r01(rng));
    const Eigen::Vector3d radial(std::cos(ang), std::sin(ang), 0.0);
    const Eigen::Vector3d mid(core.axis_xy.x(), core.axis_xy.y(), 0.5 * (core.z0 + core.z1));
    const double half = 0.5 * (core.z1 - core.z0);
    const Eigen::Vector3d z = 0.9 * half * Eigen::Vector3d::UnitZ();
    const std::array<Eigen::Vector3d, 3> p{mid + (core.a + g) * radial, mid + (core.a + g + 1.0) * radial + z,
                                           mid + (core.a + g + 1.0) * radial - z};
    const Eigen::Vector3d nu = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
    double f = -1.0;
    Eigen::Vector3d got;
    if (!tmm::cylinder_triangle_distance(core, p[0], p[1], p[2], nu, f, got)) {
      ASSERT_LT(g, 2e-7) << "case " << i;
      continue;
    }
    ASSERT_NEAR(f, g, 1e-12 + 1e-9 * g) << "case " << i;
    ASSERT_GT(got.dot(-radial), 1.0 - 1e-6) << "case " << i;
  }
}
