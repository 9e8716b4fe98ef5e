#pragma once
// The servo-rate interpolator and the hold.
//
// Streaming: the commanded position is the straight-line interpolation between
// consecutive playout entries (the same piecewise-linear path the setpoints
// describe), evaluated at any machine time. Before a stream's first playout
// time the machine waits at the first point.
//
// Hold: when the next entry is missing at the playout time of the last one
// (starved), or a hold is requested, the machine keeps its direction of
// travel and decelerates to a stop: velocity v0 falls linearly to zero over
// t_stop = max_i |v0_i| / a_max_i, so no axis exceeds its acceleration limit
// and the path stays a straight line. The hold path is also clamped to the
// envelope. Everything is closed-form in time: no integration drift.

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
  Trajectory(const std::array<double, 3>& a_max_mm_s2, const std::array<double, 3>& min_mm,
             const std::array<double, 3>& max_mm);

  // The machine is at rest at p (homing, reset).
  void set_idle(const MachinePoint& p_M) noexcept;
  // A fresh stream starts at its first entry (which equals the rest position).
  void start_stream(const PlayoutEntry& first) noexcept;

  // Advances to machine time t (never backwards), consuming the entries whose
  // playout time has passed. Returns how many entries were reached. Sets
  // `starved` when the stream ran out and a hold began.
  std::uint32_t advance(std::int64_t t_ns, PlayoutBuffer& buf, bool& starved) noexcept;

  // Starts a hold at time t from where the path is at t; drops the buffer.
  // Returns how many entries were reached on the way to t.
  std::uint32_t begin_hold(std::int64_t t_ns, PlayoutBuffer& buf) noexcept;

  TrajectoryMode mode() const noexcept { return mode_; }
  const TrajectorySample& sample() const noexcept { return cur_; }
  // True once a hold has come to rest (then the mode is idle).
  bool at_rest() const noexcept { return mode_ == TrajectoryMode::idle; }
  std::uint64_t last_sequence() const noexcept { return seg_a_.sequence; }

 private:
  void eval_stream(std::int64_t t_ns, PlayoutBuffer& buf, std::uint32_t& reached, bool& starved) noexcept;
  void start_hold(std::int64_t t_ns, const MachinePoint& p_M, const MachineVec& v_M) noexcept;
  void eval_hold(std::int64_t t_ns) noexcept;

  std::array<double, 3> a_max_;
  std::array<double, 3> min_;
  std::array<double, 3> max_;
  TrajectoryMode mode_{TrajectoryMode::idle};
  TrajectorySample cur_{};
  PlayoutEntry seg_a_{};       // segment start (last reached entry)
  MachineVec seg_v_M_{};       // velocity of the segment that ended at seg_a_
  std::int64_t t_ns_{0};
  bool first_reached_{false};
  // hold
  std::int64_t hold_t0_ns_{0};
  MachinePoint hold_p0_M_{};
  MachineVec hold_v0_M_{};
  double hold_t_stop_s_{0.0};
};

}  // namespace telemill::machine_site
