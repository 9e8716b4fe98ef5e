#pragma once
// Defense in depth: the machine re-checks every setpoint against its own
// limits, whatever the operator side promised. Pure functions of the setpoint,
// the stream so far and the limits: no clock reads, no allocation.
//
// A stream is a run of setpoints of one session. Its first setpoint must be
// where the (stopped) machine is; each further one must follow the previous
// accepted one by exactly one sequence number, one period of source time, a
// step within v_max*dt and a change of velocity within a_max*dt per axis.

#include <array>
#include <cstdint>

#include "telemill/core/clock.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/machine_site/config.hpp"

namespace telemill::machine_site {

struct StreamLimits {
  std::uint32_t machine_id{0};
  std::array<double, 3> min_mm{};
  std::array<double, 3> max_mm{};
  std::array<double, 3> v_max_mm_s{};
  std::array<double, 3> a_max_mm_s2{};
  std::array<double, 3> jump_tolerance_mm{};
  std::int64_t min_period_ns{0};
  std::int64_t max_period_ns{0};
  double period_tolerance{0.0};

  static StreamLimits from(const CoreConfig& cfg, const MachineProfile& profile);
};

class SetpointValidator {
 public:
  explicit SetpointValidator(const StreamLimits& limits) : lim_(limits) {}

  // Checks that need no stream: machine id, finite fields, period range,
  // envelope. Reason::none when the setpoint passes.
  Reason check_content(const Setpoint& sp) const noexcept;
  // The first setpoint of a fresh stream, the machine at rest at machine_p_M.
  Reason check_start(const Setpoint& sp, const MachinePoint& machine_p_M) const noexcept;
  // A setpoint continuing the active stream, received at rx (machine clock).
  Reason check_next(const Setpoint& sp, MonoTime rx) const noexcept;

  // Starts a stream with sp (already checked), received at rx.
  void begin(const Setpoint& sp, MonoTime rx, std::int64_t stale_after_ns) noexcept;
  // Records sp (already checked) as the last accepted setpoint.
  void accept(const Setpoint& sp) noexcept;
  // Ends the stream; its session may not start again.
  void end() noexcept;

  bool active() const noexcept { return active_; }
  std::uint64_t session() const noexcept { return session_; }
  // Last session that ran (or was refused for a jump): never restarted.
  bool is_retired(std::uint64_t session) const noexcept { return has_retired_ && retired_ == session; }
  void retire(std::uint64_t session) noexcept {
    retired_ = session;
    has_retired_ = true;
  }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::int64_t t0_ns() const noexcept { return t0_ns_; }
  std::int64_t src0_ns() const noexcept { return src0_ns_; }
  // Largest lateness seen in this stream (ns), for the auto latency.
  std::int64_t max_lateness_ns() const noexcept { return max_late_ns_; }
  // Lateness of a setpoint relative to the stream's first one; false when the
  // arithmetic would overflow (bogus times).
  bool lateness_ns(const Setpoint& sp, MonoTime rx, std::int64_t& out) const noexcept;
  void note_lateness(std::int64_t late_ns) noexcept {
    if (late_ns > max_late_ns_) max_late_ns_ = late_ns;
  }

  const StreamLimits& limits() const noexcept { return lim_; }

 private:
  StreamLimits lim_;
  bool active_{false};
  std::uint64_t session_{0};
  std::uint64_t retired_{0};
  bool has_retired_{false};
  std::int64_t period_ns_{0};
  std::int64_t t0_ns_{0};
  std::int64_t src0_ns_{0};
  std::int64_t stale_after_ns_{0};
  std::int64_t max_late_ns_{0};
  std::uint64_t last_seq_{0};
  std::int64_t last_src_ns_{0};
  std::int64_t last_dt_ns_{0};
  MachinePoint last_p_M_{};
  MachinePoint prev_p_M_{};
};

}  // namespace telemill::machine_site
