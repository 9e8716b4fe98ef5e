#pragma once
// A scripted hand target: a piecewise-linear path in haptic space, with
// times. Built once at set-up; sampling it is allocation-free (binary search).

#include <string>
#include <vector>

#include "telemill/core/frames.hpp"

namespace telemill {

struct TimedPoint {
  double t_s{0.0};
  HapticPoint p_H{};
};

class HandTrajectory {
 public:
  HandTrajectory() = default;
  // Times must be finite and strictly increasing, points finite; throws
  // std::invalid_argument naming the bad knot.
  explicit HandTrajectory(std::vector<TimedPoint> knots);

  // Position and velocity of the target at time t_s (held before the first
  // and after the last knot).
  void sample(double t_s, HapticPoint& p_H, HapticVec& v_H) const noexcept;
  double duration_s() const noexcept { return knots_.empty() ? 0.0 : knots_.back().t_s; }
  const std::vector<TimedPoint>& knots() const noexcept { return knots_; }

 private:
  std::vector<TimedPoint> knots_;
};

}  // namespace telemill
