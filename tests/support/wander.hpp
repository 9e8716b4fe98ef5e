#pragma once
// A wandering haptic hand and the run of the analysis step it drives, with
// the liveness check every such run makes: the tool may not stand still
// while a short free move would bring it nearer the hand. Shared by the
// core (analytic scenes) and mesh analysis tests.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "draw.hpp"
#include "telemill/core/analysis.hpp"

namespace telemill::testing {

// A haptic point wandering between lo and hi: it heads for random goals,
// many of them inside whatever is there, so it keeps pushing on it.
class Wander {
 public:
  Wander(std::uint32_t seed, Eigen::Vector3d lo, Eigen::Vector3d hi, double speed_mm_step)
      : rng_(seed), lo_(std::move(lo)), hi_(std::move(hi)), speed_(speed_mm_step) {
    p_ = 0.5 * (lo_ + hi_);
    p_.z() = hi_.z();
    goal_ = pick();
  }
  MachinePoint next() {
    if (u_(rng_) < 0.02) goal_ = pick();
    const Eigen::Vector3d d = goal_ - p_;
    const double n = d.norm();
    if (n > 1e-12) p_ += d * (std::min(n, speed_) / n);
    return MachinePoint(p_);
  }

 private:
  Eigen::Vector3d pick() { return lo_ + draw3(u_, rng_).cwiseProduct(hi_ - lo_); }
  std::mt19937 rng_;
  std::uniform_real_distribution<double> u_{0.0, 1.0};
  Eigen::Vector3d lo_, hi_, p_, goal_;
  double speed_;
};

struct Outcome {
  std::vector<MachinePoint> path;
  int collisions{0};
  // Longest run of steps in which the tool did not move although a short
  // free move would have brought it nearer the hand: the braking guard may
  // stop the tool for a step, but a search that cannot leave its start
  // holds it there for good. (Resting on the surface with the hand inside
  // the part beneath it is no stall: nothing free is nearer.)
  int longest_stall{0};
  int longest_stall_end{-1};
};

// Whether a free straight move of 0.05 mm from p, in one of 26 directions,
// ends at least 0.01 mm nearer the hand.
inline bool could_approach(const Stencil& st, const Eigen::Vector3d& p, const Eigen::Vector3d& hand) {
  const double now = (hand - p).norm();
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      for (int k = -1; k <= 1; ++k) {
        if (i == 0 && j == 0 && k == 0) continue;
        const Eigen::Vector3d q = p + 0.05 * Eigen::Vector3d(i, j, k).normalized();
        if ((hand - q).norm() > now - 0.01) continue;
        if (!st.collides(MachinePoint(q)) && !st.sweep_collides(MachinePoint(p), MachinePoint(q))) return true;
      }
    }
  }
  return false;
}

inline Outcome run(const VirtualToolModel& model, const MachinePoint& start, Wander w, int steps) {
  VirtualTool vt;
  vt.p_M = start;
  Outcome o;
  o.path.push_back(vt.p_M);
  int stall = 0;
  for (int k = 0; k < steps; ++k) {
    const MachinePoint hand = w.next();
    const Eigen::Vector3d before = vt.p_M.v;
    const Status st = model.step(hand, model.profile().update_period_s(), vt);
    EXPECT_EQ(st, Status::ok) << "step " << k;
    if (st != Status::ok) break;
    if (vt.has(kCollision)) ++o.collisions;
    o.path.push_back(vt.p_M);
    stall = vt.p_M.v == before && could_approach(model.stencil(), before, hand.v) ? stall + 1 : 0;
    if (stall > o.longest_stall) {
      o.longest_stall = stall;
      o.longest_stall_end = k;
    }
  }
  return o;
}

// A run of this many motionless steps with the hand away is a stuck search,
// not the braking guard: a guard stop lasts a step or two.
constexpr int kMaxStallSteps = 10;

}  // namespace telemill::testing
