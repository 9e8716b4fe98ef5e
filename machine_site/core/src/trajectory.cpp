#include "telemill/machine_site/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "telemill/core/speed_limit.hpp"

namespace telemill::machine_site {

namespace {
Eigen::Vector3d vec(const std::array<double, 3>& a) {
  return Eigen::Vector3d(a[0], a[1], a[2]);
}
}  // namespace

Trajectory::Trajectory(const std::array<double, 3>& v_max_mm_s, const std::array<double, 3>& a_max_mm_s2,
                       const std::array<double, 3>& min_mm, const std::array<double, 3>& max_mm)
    : v_max_(v_max_mm_s), a_max_(a_max_mm_s2), min_(min_mm), max_(max_mm) {}

void Trajectory::set_idle(const MachinePoint& p_M) noexcept {
  mode_ = TrajectoryMode::idle;
  hold_finishing_ = false;
  cur_.p_M = p_M;
  cur_.v_M = MachineVec{};
  seg_a_.p_M = p_M;
  seg_v_M_ = MachineVec{};
  seg_step_M_ = MachineVec{};
}

void Trajectory::start_stream(const PlayoutEntry& first, std::int64_t period_ns) noexcept {
  mode_ = TrajectoryMode::stream;
  hold_finishing_ = false;
  seg_a_ = first;
  seg_v_M_ = MachineVec{};
  seg_step_M_ = MachineVec{};
  first_reached_ = false;
  period_ns_ = period_ns;
  // The same per-period bound the operator station brakes with (a station
  // period of period_ns / 1e9 s gives bit-identical brake steps).
  max_dstep_mm_ = period_ns > 0
                      ? make_step_limits(vec(v_max_), vec(a_max_), static_cast<double>(period_ns) / 1e9).max_dstep_mm
                      : Eigen::Vector3d::Zero();
  cur_.p_M = first.p_M;
  cur_.v_M = MachineVec{};
}

std::uint32_t Trajectory::advance(std::int64_t t_ns, PlayoutBuffer& buf, bool& starved) noexcept {
  starved = false;
  t_ns = std::max(t_ns, t_ns_);
  t_ns_ = t_ns;
  std::uint32_t reached = 0;
  if (mode_ == TrajectoryMode::stream) {
    eval_stream(t_ns, buf, reached, starved);
  } else if (mode_ == TrajectoryMode::hold) {
    eval_hold(t_ns, reached);
  }
  return reached;
}

std::uint32_t Trajectory::begin_hold(std::int64_t t_ns, PlayoutBuffer& buf) noexcept {
  std::uint32_t reached = 0;
  if (mode_ == TrajectoryMode::stream) {
    bool starved = false;
    t_ns = std::max(t_ns, t_ns_);
    t_ns_ = t_ns;
    eval_stream(t_ns, buf, reached, starved);
    if (!starved) {
      if (t_ns < seg_a_.play_ns) {
        // Before the first playout time: the stream never moved.
        set_idle(seg_a_.p_M);
      } else if (t_ns == seg_a_.play_ns || buf.empty()) {
        // Exactly on a knot: brake from it.
        start_braking();
        eval_hold(t_ns, reached);
      } else {
        // Mid-segment: finish it (the station checked it and the braking
        // from its end), then brake.
        mode_ = TrajectoryMode::hold;
        hold_finishing_ = true;
        hold_b_ = buf.front();
        eval_hold(t_ns, reached);
      }
    }
  }
  buf.clear();
  return reached;
}

void Trajectory::eval_stream(std::int64_t t_ns, PlayoutBuffer& buf, std::uint32_t& reached, bool& starved) noexcept {
  if (!first_reached_ && t_ns >= seg_a_.play_ns) {
    first_reached_ = true;
    ++reached;
  }
  while (!buf.empty() && buf.front().play_ns <= t_ns) {
    const PlayoutEntry& e = buf.front();
    const double dt_s = static_cast<double>(e.play_ns - seg_a_.play_ns) * 1e-9;
    seg_step_M_ = e.p_M - seg_a_.p_M;
    seg_v_M_ = dt_s > 0.0 ? seg_step_M_ / dt_s : MachineVec{};
    seg_a_ = e;
    buf.pop();
    ++reached;
  }
  if (t_ns <= seg_a_.play_ns) {
    // Waiting for the first playout time, or exactly on an entry.
    cur_.p_M = seg_a_.p_M;
    cur_.v_M = t_ns < seg_a_.play_ns ? MachineVec{} : seg_v_M_;
    return;
  }
  if (!buf.empty()) {
    const PlayoutEntry& b = buf.front();
    const double span_s = static_cast<double>(b.play_ns - seg_a_.play_ns) * 1e-9;
    const double frac = static_cast<double>(t_ns - seg_a_.play_ns) * 1e-9 / span_s;
    const MachineVec d = b.p_M - seg_a_.p_M;
    cur_.p_M = seg_a_.p_M + d * frac;
    cur_.v_M = d / span_s;
    return;
  }
  // Starved: the path ended at seg_a_ and nothing follows. Brake from there,
  // as from its playout time.
  starved = true;
  start_braking();
  eval_hold(t_ns, reached);
}

void Trajectory::start_braking() noexcept {
  hold_finishing_ = false;
  brake_t0_ns_ = seg_a_.play_ns;
  brake_p0_M_ = seg_a_.p_M.v;
  brake_step_M_ = period_ns_ > 0 ? brake_step(seg_step_M_.v, max_dstep_mm_) : Eigen::Vector3d::Zero();
  mode_ = brake_step_M_ == Eigen::Vector3d::Zero() ? TrajectoryMode::idle : TrajectoryMode::hold;
  if (mode_ == TrajectoryMode::idle) output(brake_p0_M_, Eigen::Vector3d::Zero());
}

void Trajectory::eval_hold(std::int64_t t_ns, std::uint32_t& reached) noexcept {
  if (hold_finishing_) {
    if (t_ns < hold_b_.play_ns) {
      const double span_s = static_cast<double>(hold_b_.play_ns - seg_a_.play_ns) * 1e-9;
      const double frac = static_cast<double>(t_ns - seg_a_.play_ns) * 1e-9 / span_s;
      const Eigen::Vector3d d = hold_b_.p_M.v - seg_a_.p_M.v;
      output(seg_a_.p_M.v + d * frac, d / span_s);
      return;
    }
    // The segment is done: its end is an executed entry.
    const double dt_s = static_cast<double>(hold_b_.play_ns - seg_a_.play_ns) * 1e-9;
    seg_step_M_ = hold_b_.p_M - seg_a_.p_M;
    seg_v_M_ = seg_step_M_ / dt_s;
    seg_a_ = hold_b_;
    ++reached;
    start_braking();
    if (mode_ == TrajectoryMode::idle) return;
  }
  if (mode_ != TrajectoryMode::hold) return;
  // Whole braking steps already done (each ends on a knot), then the one in
  // progress. Knots are summed exactly as the station sums them.
  while (t_ns >= brake_t0_ns_ + period_ns_) {
    brake_p0_M_ += brake_step_M_;
    brake_t0_ns_ += period_ns_;
    brake_step_M_ = brake_step(brake_step_M_, max_dstep_mm_);
    if (brake_step_M_ == Eigen::Vector3d::Zero()) {
      mode_ = TrajectoryMode::idle;
      output(brake_p0_M_, Eigen::Vector3d::Zero());
      return;
    }
  }
  const double period_s = static_cast<double>(period_ns_) / 1e9;
  const double frac = static_cast<double>(t_ns - brake_t0_ns_) * 1e-9 / period_s;
  output(brake_p0_M_ + brake_step_M_ * frac, brake_step_M_ / period_s);
}

void Trajectory::output(const Eigen::Vector3d& p_in, const Eigen::Vector3d& v_in) noexcept {
  Eigen::Vector3d p = p_in;
  Eigen::Vector3d v = v_in;
  // Last resort: never leave the envelope, even if the stream ran at the
  // boundary at full speed (the operator side's braking guard should make
  // this unnecessary).
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (p[i] < min_[u]) {
      p[i] = min_[u];
      v[i] = 0.0;
    } else if (p[i] > max_[u]) {
      p[i] = max_[u];
      v[i] = 0.0;
    }
  }
  cur_.p_M = MachinePoint(p);
  cur_.v_M = MachineVec(v);
}

}  // namespace telemill::machine_site
