// The exact bounds the culls rest on: the stick bound of a swept query and
// the tool's extent along a direction.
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

// The stick bound that prunes swept queries is a lower bound on the true
// distance (sampled densely along the move), and a tight one: within the
// search's allowance for a cylinder, exact for a segment core. A bound that
// overshoots would skip a triangle the move really meets.
TEST(Convex, SweptBallBoundIsALowerBoundAndTight) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  double worst_over = -1e9, worst_slack_ball = 0.0, worst_slack_cyl = 0.0;
  for (int trial = 0; trial < 4000; ++trial) {
    tmm::ToolCore core = random_core(rng, u, r01, trial % 2 != 0);
    core.margin = trial % 2 == 0 ? 1.5 * r01(rng) : 0.0;
    const Eigen::Vector3d centre = telemill::testing::draw3(u, rng);
    const Eigen::Vector3d d = telemill::testing::draw3(u, rng) * (trial % 3 == 0 ? 0.05 : 1.0);
    const double rho = 0.1 * r01(rng);
    double sampled = 1e300;
    constexpr int kSamples = 20000;
    for (int k = 0; k <= kSamples; ++k) {
      const double t = static_cast<double>(k) / kSamples;
      sampled = std::min(sampled, tmm::point_core_distance(core, centre - t * d) - rho - core.margin);
    }
    const double bound = tmm::swept_ball_lower_bound(core, centre, d, rho);
    // Asked only whether it reaches a value, the bound may stop early, and
    // answers as the whole bound does, for values about the answer.
    for (const double enough : {bound - 1e-3, bound - 1e-12, bound, bound + 1e-12, bound + 1e-3, sampled}) {
      ASSERT_EQ(tmm::swept_ball_lower_bound(core, centre, d, rho, enough) >= enough, bound >= enough)
          << "trial " << trial << ", enough " << enough;
    }
    // The sampled minimum is within |d| / kSamples of the true one.
    const double sample_err = d.norm() / kSamples;
    worst_over = std::max(worst_over, bound - (sampled + sample_err));
    ASSERT_LE(bound, sampled + sample_err + 1e-12) << "trial " << trial << ": the bound overshoots";
    const double slack = sampled - bound;
    if (core.a == 0.0) {
      worst_slack_ball = std::max(worst_slack_ball, slack);
      ASSERT_LE(slack, sample_err + 1e-9) << "trial " << trial << ": the closed form is exact";
    } else {
      worst_slack_cyl = std::max(worst_slack_cyl, slack);
      ASSERT_LE(slack, 0.0082 * d.norm() + sample_err + 1e-12) << "trial " << trial;
    }
  }
  std::printf("stick bound: worst overshoot %.3g mm, worst slack %.3g mm (segment core), %.3g mm (cylinder)\n",
              worst_over, worst_slack_ball, worst_slack_cyl);
}

// The tool's extent along a direction bounds every point of the swept tool
// (core, grown by the margin, at every point of the move) and is reached at
// both ends, for segment and cylinder cores. An extent too narrow would let a
// plane cull a triangle the tool really meets.
TEST(Convex, ToolExtentAlongBoundsTheSweptToolAndIsReached) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 20000; ++trial) {
    tmm::ToolCore core = random_core(rng, u, r01, trial % 2 != 0);
    core.margin = trial % 3 == 0 ? 0.0 : 1.5 * r01(rng);
    // Vertical, horizontal and general directions.
    Eigen::Vector3d n = telemill::testing::draw3(g, rng);
    if (trial % 7 == 0) n = Eigen::Vector3d(0.0, 0.0, trial % 2 == 0 ? 1.0 : -1.0);
    if (trial % 7 == 1) n.z() = 0.0;
    n.normalize();
    const Eigen::Vector3d d = telemill::testing::draw3(u, rng) * (trial % 4 == 0 ? 0.0 : 0.3);
    const tmm::Extent e = tmm::tool_extent_along(core, n, d);
    for (int k = 0; k < 50; ++k) {
      const double ang = 6.283185307179586 * r01(rng), rad = core.a * std::sqrt(r01(rng));
      Eigen::Vector3d p(core.axis_xy.x() + rad * std::cos(ang), core.axis_xy.y() + rad * std::sin(ang),
                        core.z0 + (core.z1 - core.z0) * r01(rng));
      const double grow = core.margin * std::cbrt(r01(rng));
      p += grow * telemill::testing::draw3(g, rng).normalized();
      p += r01(rng) * d;
      const double proj = n.dot(p);
      ASSERT_GE(proj, e.lo - 1e-12) << "trial " << trial;
      ASSERT_LE(proj, e.hi + 1e-12) << "trial " << trial;
    }
    // The ends are reached: the core's support point, moved to the margin,
    // at the end of the move that lies farther out.
    const double lo_reached = n.dot(core.support(-n)) - core.margin + std::min(0.0, n.dot(d));
    const double hi_reached = n.dot(core.support(n)) + core.margin + std::max(0.0, n.dot(d));
    ASSERT_NEAR(e.lo, lo_reached, 1e-12) << "trial " << trial;
    ASSERT_NEAR(e.hi, hi_reached, 1e-12) << "trial " << trial;
  }
}
