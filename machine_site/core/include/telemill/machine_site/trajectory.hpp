#pragma once
// The servo-rate interpolator and the hold.
//
// Streaming: the commanded position is the straight-line interpolation between
// consecutive playout entries (the same piecewise-linear path the setpoints
// describe), evaluated at any machine time. Before a stream's first playout
// time the machine waits at the first point.
//
// Hold (starved stream, rejected setpoint, feed hold, link lost): the machine
// must stay on the path the operator station proved free, because it cannot
// see the stencil. The station commits a setpoint p_k only if discrete
// direction-preserving braking from it, s_{j+1} = brake_step(s_j, a_max T^2)
// one step per stream period T, stops on a free segment inside the envelope
// (docs/core.md, "braking invariant"). So the hold first finishes the segment
// in progress (to the last entry reached or being approached, p_k), then
// plays exactly those braking steps as virtual knots p_{j+1} = p_j + s_{j+1},
// one per T and interpolated linearly like stream segments, until the step is
// zero; then the machine is at rest (idle). All axes stop together on the
// line of the last step. A hold that starts exactly on a knot brakes from
// that knot; one that starts before the stream moved leaves it where it is.
// The path is also clamped to the envelope (last resort). Everything is
// closed-form per segment and allocation-free.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "telemill/core/frames.hpp"
#include "telemill/machine_site/playout.hpp"

namespace telemill::machine_site {

enum class TrajectoryMode : std::uint8_t { idle, stream, hold };

struct TrajectorySample {
  MachinePoint p_M{};
  MachineVec v_M{};  // mm/s
};

class Trajectory {
 public:
  Trajectory(const std::array<double, 3>& v_max_mm_s, const std::array<double, 3>& a_max_mm_s2,
             const std::array<double, 3>& min_mm, const std::array<double, 3>& max_mm);

  // The machine is at rest at p (homing, reset, e-stop).
  void set_idle(const MachinePoint& p_M) noexcept;
  // A fresh stream starts at its first entry (which equals the rest position).
  // period_ns is the stream's validated period (> 0): the period of its
  // braking steps if it ends in a hold.
  void start_stream(const PlayoutEntry& first, std::int64_t period_ns) noexcept;

  // Advances to machine time t (never backwards), consuming the entries whose
  // playout time has passed. Returns how many entries were reached (in a
  // hold: the entry whose segment the hold finished). Sets `starved` when
  // the stream ran out and a hold began.
  std::uint32_t advance(std::int64_t t_ns, PlayoutBuffer& buf, bool& starved) noexcept;

  // Starts a hold at time t (see above); drops the buffer beyond the entry
  // being approached. Returns how many entries were reached on the way to t.
  std::uint32_t begin_hold(std::int64_t t_ns, PlayoutBuffer& buf) noexcept;

  TrajectoryMode mode() const noexcept { return mode_; }
  const TrajectorySample& sample() const noexcept { return cur_; }
  // True once a hold has come to rest (then the mode is idle).
  bool at_rest() const noexcept { return mode_ == TrajectoryMode::idle; }
  std::uint64_t last_sequence() const noexcept { return seg_a_.sequence; }

 private:
  void eval_stream(std::int64_t t_ns, PlayoutBuffer& buf, std::uint32_t& reached, bool& starved) noexcept;
  // Brakes from the knot seg_a_ (reached at its playout time) with the step
  // that ended there.
  void start_braking() noexcept;
  void eval_hold(std::int64_t t_ns, std::uint32_t& reached) noexcept;
  void output(const Eigen::Vector3d& p, const Eigen::Vector3d& v) noexcept;

  std::array<double, 3> v_max_;
  std::array<double, 3> a_max_;
  std::array<double, 3> min_;
  std::array<double, 3> max_;
  TrajectoryMode mode_{TrajectoryMode::idle};
  TrajectorySample cur_{};
  PlayoutEntry seg_a_{};     // segment start (last reached entry)
  MachineVec seg_v_M_{};     // velocity of the segment that ended at seg_a_
  MachineVec seg_step_M_{};  // displacement of that segment (the last executed step)
  std::int64_t t_ns_{0};
  bool first_reached_{false};
  std::int64_t period_ns_{0};                              // the stream's period T
  Eigen::Vector3d max_dstep_mm_{Eigen::Vector3d::Zero()};  // a_max T^2 (shrunk), per axis
  // hold
  bool hold_finishing_{false};  // still on the segment seg_a_ -> hold_b_
  PlayoutEntry hold_b_{};
  std::int64_t brake_t0_ns_{0};                            // start time of the current braking step
  Eigen::Vector3d brake_p0_M_{Eigen::Vector3d::Zero()};    // its start knot
  Eigen::Vector3d brake_step_M_{Eigen::Vector3d::Zero()};  // its displacement over T
};

}  // namespace telemill::machine_site
