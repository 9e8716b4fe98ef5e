// Speed and acceleration limiting (§5.8): the bounds always hold, the
// direction is kept, and an approach to a fixed goal stops on it without
// overshoot.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "draw.hpp"
#include "telemill/core/speed_limit.hpp"
#include "telemill/core/virtual_tool.hpp"

namespace telemill {
namespace {

StepLimits limits(double v, double a, double T) {
  return make_step_limits(Eigen::Vector3d(v, v, v * 0.5), Eigen::Vector3d(a, a, a * 0.6), T);
}

bool within(const Eigen::Vector3d& x, const Eigen::Vector3d& bound) {
  for (int i = 0; i < 3; ++i) {
    if (std::abs(x[i]) > bound[i] * (1.0 + kLimitCheckRelTol) + 1e-15) return false;
  }
  return true;
}

double parallel(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return a.normalized().dot(b.normalized());
}

TEST(CoreSpeedLimit, ScalesByLargestRatioKeepingDirection) {
  const Eigen::Vector3d max(1.0, 2.0, 0.5);
  bool limited = false;
  const Eigen::Vector3d d(3.0, 1.0, -0.5);  // ratios 3, 0.5, 1
  const Eigen::Vector3d s = limit_speed(d, max, &limited);
  EXPECT_TRUE(limited);
  EXPECT_NEAR((s - d / 3.0).norm(), 0.0, 1e-15);
  const Eigen::Vector3d small(0.5, 1.0, 0.1);
  EXPECT_EQ(limit_speed(small, max, &limited), small);
  EXPECT_FALSE(limited);
}

TEST(CoreSpeedLimit, BrakeKeepsDirectionAndStops) {
  const StepLimits lim = limits(60, 500, 0.01);
  Eigen::Vector3d s(0.5, -0.2, 0.1);
  const Eigen::Vector3d dir = s.normalized();
  const double len0 = s.norm();
  const double predicted = braking_distance_mm(len0, along_limit(dir, lim.max_dstep_mm));
  double travelled = 0.0;
  int n = 0;
  while (s.norm() > 0.0 && n < 1000) {
    const Eigen::Vector3d next = brake_step(s, lim.max_dstep_mm);
    EXPECT_TRUE(within(next - s, lim.max_dstep_mm));
    if (next.norm() > 0.0) {
      EXPECT_NEAR(parallel(next, dir), 1.0, 1e-12);
    }
    travelled += next.norm();
    s = next;
    ++n;
  }
  EXPECT_LT(n, 1000);
  EXPECT_NEAR(travelled, predicted, 1e-12);
}

TEST(CoreSpeedLimit, StoppingStepIsTheLargestThatFits) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> D(0.0, 20.0), d(1e-4, 0.1);
  for (int i = 0; i < 20000; ++i) {
    const double dist = D(rng);
    const double dstep = d(rng);
    const double s = max_stopping_step_mm(dist, dstep);
    EXPECT_LE(s + braking_distance_mm(s, dstep), dist * (1 + 1e-12) + 1e-15);
    const double bigger = s * (1 + 1e-9) + 1e-12;
    if (s < dist) {
      EXPECT_GT(bigger + braking_distance_mm(bigger, dstep), dist);
    }
  }
}

// A fixed goal from rest, in a straight line: every step along the goal
// direction, bounds held, arrival exact, no step beyond the goal.
TEST(CoreSpeedLimit, ApproachStopsWithoutOvershoot) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  const StepLimits lim = limits(60, 500, 0.01);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d goal = testing::draw3(u, rng).cwiseProduct(Eigen::Vector3d(1.0, 1.0, 0.3));
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    const Eigen::Vector3d dir = goal.normalized();
    int k = 0;
    for (; k < 5000 && (goal - p).norm() > 1e-12; ++k) {
      const LimitedStep r = limit_step(s, goal - p, (goal - p).norm(), lim);
      ASSERT_TRUE(within(r.step, lim.max_step_mm));
      ASSERT_TRUE(within(r.step - s, lim.max_dstep_mm));
      if (r.step.norm() > 0.0) {
        ASSERT_NEAR(parallel(r.step, dir), 1.0, 1e-9);
      }
      p += r.step;
      s = r.step;
      // Never past the goal: the remaining displacement still points forward.
      ASSERT_GE((goal - p).dot(dir), -1e-12);
    }
    EXPECT_LT(k, 5000);
    EXPECT_LT((goal - p).norm(), 1e-12);
    // And it can stop there: the last step is within one acceleration step.
    EXPECT_TRUE(within(s, lim.max_dstep_mm));
  }
}

// Arbitrary previous steps and goals: the bounds always hold; when the
// previous step is along the goal, so is the result.
TEST(CoreSpeedLimit, BoundsHoldForArbitraryInput) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0), g(-10.0, 10.0), len(0.0, 1.0);
  const StepLimits lim = limits(60, 500, 0.01);
  int kept = 0;
  for (int i = 0; i < 100000; ++i) {
    Eigen::Vector3d s = testing::draw3(u, rng);
    s = s.cwiseProduct(lim.max_step_mm);
    Eigen::Vector3d goal = testing::draw3(g, rng);
    const bool aligned = (i % 4) == 0;
    if (aligned) goal = s.normalized() * g(rng) * 10.0;
    const LimitedStep r = limit_step(s, goal, goal.norm() * (1.0 + len(rng)), lim);
    ASSERT_TRUE(within(r.step, lim.max_step_mm)) << i;
    ASSERT_TRUE(within(r.step - s, lim.max_dstep_mm)) << i;
    if (aligned && goal.dot(s) > 0 && r.step.norm() > 0.0) {
      EXPECT_NEAR(parallel(r.step, goal), 1.0, 1e-9);
      ++kept;
    }
  }
  EXPECT_GT(kept, 1000);
}

TEST(CoreSpeedLimit, FlagsSayWhichLimitActed) {
  const StepLimits lim = limits(1.4, 14, 1.0 / 30);
  // From rest toward a far goal: acceleration binds first.
  LimitedStep r = limit_step(Eigen::Vector3d::Zero(), Eigen::Vector3d(10, 0, 0), 10.0, lim);
  EXPECT_TRUE(r.flags & kAccelLimited);
  // At full speed toward a far goal: the speed limit binds.
  const Eigen::Vector3d full(lim.max_step_mm.x(), 0, 0);
  r = limit_step(full, Eigen::Vector3d(10, 0, 0), 10.0, lim);
  EXPECT_TRUE(r.flags & kSpeedLimited);
  EXPECT_NEAR(r.step.x(), lim.max_step_mm.x(), 1e-15);
  // A goal within reach at rest, small enough to stop on: no limiter.
  r = limit_step(Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-3, 0, 0), 1e-3, lim);
  EXPECT_EQ(r.flags, 0u);
  EXPECT_EQ(r.step, Eigen::Vector3d(1e-3, 0, 0));
}

}  // namespace
}  // namespace telemill
