#include "telemill/machine_site/trajectory.hpp"

#include <algorithm>
#include <cmath>

namespace telemill::machine_site {

Trajectory::Trajectory(const std::array<double, 3>& a_max_mm_s2, const std::array<double, 3>& min_mm,
                       const std::array<double, 3>& max_mm)
    : a_max_(a_max_mm_s2), min_(min_mm), max_(max_mm) {}

void Trajectory::set_idle(const MachinePoint& p_M) noexcept {
  mode_ = TrajectoryMode::idle;
  cur_.p_M = p_M;
  cur_.v_M = MachineVec{};
  seg_a_.p_M = p_M;
  seg_v_M_ = MachineVec{};
}

void Trajectory::start_stream(const PlayoutEntry& first) noexcept {
  mode_ = TrajectoryMode::stream;
  seg_a_ = first;
  seg_v_M_ = MachineVec{};
  first_reached_ = false;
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
    eval_hold(t_ns);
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
    if (!starved) start_hold(t_ns, cur_.p_M, cur_.v_M);
  }
  buf.clear();
  return reached;
}

void Trajectory::eval_stream(std::int64_t t_ns, PlayoutBuffer& buf, std::uint32_t& reached,
                             bool& starved) noexcept {
  if (!first_reached_ && t_ns >= seg_a_.play_ns) {
    first_reached_ = true;
    ++reached;
  }
  while (!buf.empty() && buf.front().play_ns <= t_ns) {
    const PlayoutEntry& e = buf.front();
    const double dt_s = static_cast<double>(e.play_ns - seg_a_.play_ns) * 1e-9;
    seg_v_M_ = dt_s > 0.0 ? (e.p_M - seg_a_.p_M) / dt_s : MachineVec{};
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
  // Starved: the path ended at seg_a_ and nothing follows. Decelerate from
  // the velocity the path had when it reached seg_a_.
  starved = true;
  start_hold(seg_a_.play_ns, seg_a_.p_M, seg_v_M_);
  eval_hold(t_ns);
}

void Trajectory::start_hold(std::int64_t t_ns, const MachinePoint& p_M, const MachineVec& v_M) noexcept {
  mode_ = TrajectoryMode::hold;
  hold_t0_ns_ = t_ns;
  hold_p0_M_ = p_M;
  hold_v0_M_ = v_M;
  double t_stop = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    t_stop = std::max(t_stop, std::fabs(v_M[static_cast<int>(i)]) / a_max_[i]);
  }
  hold_t_stop_s_ = t_stop;
  cur_.p_M = p_M;
  cur_.v_M = v_M;
  if (t_stop <= 0.0) {
    mode_ = TrajectoryMode::idle;
    cur_.v_M = MachineVec{};
  }
}

void Trajectory::eval_hold(std::int64_t t_ns) noexcept {
  const double tau = std::max(0.0, static_cast<double>(t_ns - hold_t0_ns_) * 1e-9);
  Eigen::Vector3d p;
  Eigen::Vector3d v;
  if (tau >= hold_t_stop_s_) {
    p = hold_p0_M_.v + hold_v0_M_.v * (0.5 * hold_t_stop_s_);
    v.setZero();
    mode_ = TrajectoryMode::idle;
  } else {
    p = hold_p0_M_.v + hold_v0_M_.v * (tau - tau * tau / (2.0 * hold_t_stop_s_));
    v = hold_v0_M_.v * (1.0 - tau / hold_t_stop_s_);
  }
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
