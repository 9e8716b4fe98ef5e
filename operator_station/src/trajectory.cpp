#include "telemill/operator_station/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace telemill {

HandTrajectory::HandTrajectory(std::vector<TimedPoint> knots) : knots_(std::move(knots)) {
  if (knots_.empty()) throw std::invalid_argument("hand trajectory: no points");
  for (std::size_t i = 0; i < knots_.size(); ++i) {
    const auto& k = knots_[i];
    if (!std::isfinite(k.t_s) || !k.p_H.all_finite()) {
      throw std::invalid_argument("hand trajectory: point " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(k.t_s > knots_[i - 1].t_s)) {
      throw std::invalid_argument("hand trajectory: time of point " + std::to_string(i) + " does not increase (" +
                                  std::to_string(k.t_s) + " s)");
    }
  }
}

void HandTrajectory::sample(double t_s, HapticPoint& p_H, HapticVec& v_H) const noexcept {
  if (knots_.empty()) {
    p_H = HapticPoint{};
    v_H = HapticVec{};
    return;
  }
  if (t_s <= knots_.front().t_s) {
    p_H = knots_.front().p_H;
    v_H = HapticVec{};
    return;
  }
  if (t_s >= knots_.back().t_s) {
    p_H = knots_.back().p_H;
    v_H = HapticVec{};
    return;
  }
  // First knot with time > t_s; the segment is [it-1, it].
  const auto it =
      std::upper_bound(knots_.begin(), knots_.end(), t_s, [](double t, const TimedPoint& k) { return t < k.t_s; });
  const TimedPoint& b = *it;
  const TimedPoint& a = *(it - 1);
  const double dt = b.t_s - a.t_s;
  const double u = (t_s - a.t_s) / dt;
  const HapticVec d = b.p_H - a.p_H;
  p_H = a.p_H + d * u;
  v_H = d / dt;
}

}  // namespace telemill
