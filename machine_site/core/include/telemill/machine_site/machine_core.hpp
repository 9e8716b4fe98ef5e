#pragma once
// The machine-site core: setpoints and commands in, motor targets and status
// out, independent of any transport.
//
// Threads: a transport calls the MachineInbox methods from its own thread
// (on_setpoint from one thread at a time, on_command from one thread at a
// time, on_peer_alive from any); they only push into bounded lock-free rings
// (overflow is counted). Everything else happens in step(), called by one
// servo thread once per servo period with the time of a telemill::Clock, so
// the same core runs in real time or in lock-step simulated time.
// step() does not allocate, lock, log or throw.
//
// States (see docs/machine_site.md): DISABLED -> enable -> NEEDS_HOME -> home
// -> READY -> fresh stream -> RUNNING -> (starved, rejected setpoint, feed
// hold, link lost) -> HOLD -> fresh stream / resume / reset. FAULT (drive
// fault, lost steps) and ESTOP stop step output at once and need reset; after
// either the position is unknown, so the machine needs homing again.

#include <array>
#include <atomic>
#include <cstdint>

#include "telemill/core/clock.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/spsc_ring.hpp"
#include "telemill/core/status.hpp"
#include "telemill/machine_site/backlash.hpp"
#include "telemill/machine_site/catchup.hpp"
#include "telemill/machine_site/config.hpp"
#include "telemill/machine_site/drive.hpp"
#include "telemill/machine_site/playout.hpp"
#include "telemill/machine_site/trajectory.hpp"
#include "telemill/machine_site/validator.hpp"

namespace telemill::machine_site {

// One stream's playout, kept for the summary: the latency chosen at its
// start, what it was chosen from, and how late its setpoints came.
struct StreamRecord {
  double latency_s{0.0};         // playout latency fixed at the start
  double link_spread_s{-1.0};    // heartbeat delay spread it was chosen from (-1: none)
  double worst_late_s{0.0};      // latest accepted setpoint, relative to the first
  double late_after_end_s{0.0};  // latest of its setpoints that came after it ended
  Reason ended_by{Reason::none};
  bool ended{false};
};

class MachineCore final : public MachineInbox {
 public:
  static constexpr std::size_t kStreamRecords = 32;
  static constexpr std::size_t kSetpointInbox = 1024;
  static constexpr std::size_t kCommandInbox = 64;

  // Validates profile and config (throws std::invalid_argument naming the
  // field). The backend and sink must outlive the core.
  MachineCore(const MachineProfile& profile, const CoreConfig& cfg, DriveBackend& drive, StatusSink& sink);

  // ---- MachineInbox: transport threads ----
  void on_setpoint(const Setpoint& sp, MonoTime rx_time) noexcept override;
  void on_command(const Command& cmd, MonoTime rx_time) noexcept override;
  void on_peer_alive(bool alive, MonoTime at) noexcept override;
  void on_link_quality(const LinkQuality& q) noexcept override;
  void on_peer_lost(const Origin& participant, MonoTime at) noexcept override;
  // A setpoint that a check in the receive path (the part guard) refused:
  // it takes its place in the stream as a rejection with `why`, so a stream
  // that carries it holds and never plays it. Same thread rules as
  // on_setpoint().
  void on_setpoint_refused(const Setpoint& sp, Reason why, MonoTime rx_time) noexcept;

  // ---- servo thread ----
  // One servo cycle at machine time now. Returns the drive's status when a
  // drive call failed (the core has then faulted), ok otherwise.
  Status step(MonoTime now) noexcept;

  Nanos servo_period() const noexcept { return servo_period_; }
  // The status as of the last step() (servo thread, or after it stopped).
  const MachineStatus& status() const noexcept { return status_; }
  MachineState state() const noexcept { return state_; }
  // Path position (what the machine is commanded to, compensation removed).
  const MachinePoint& commanded_p_M() const noexcept { return traj_.sample().p_M; }
  const MachineVec& commanded_v_M() const noexcept { return traj_.sample().v_M; }
  const std::array<double, 3>& backlash_offset_mm() const noexcept { return backlash_.offset_mm(); }
  bool backlash_slewing(int axis) const noexcept { return backlash_.slewing(axis); }
  // True while the motor is on its way back to the path after a servo stall.
  bool catching_up() const noexcept { return catchup_.active(); }
  std::uint64_t stall_resyncs() const noexcept { return stall_resyncs_; }
  // Largest table-to-path distance including backlash take-ups (status
  // carries the one outside take-ups, where the proxy bound applies).
  double max_tracking_error_incl_takeup_mm() const noexcept { return max_tracking_error_incl_takeup_mm_; }
  const DriveFeedback& feedback() const noexcept { return fb_; }
  // Period of the running (or last) stream, seconds; 0 before any stream.
  double stream_period_s() const noexcept { return static_cast<double>(validator_.period_ns()) * 1e-9; }
  const MachineProfile& profile() const noexcept { return profile_; }
  const CoreConfig& config() const noexcept { return cfg_; }
  // The first kStreamRecords streams (servo thread, or after it stopped), and
  // how many there were in all.
  const StreamRecord* streams() const noexcept { return streams_.data(); }
  std::size_t streams_kept() const noexcept { return streams_total_ < kStreamRecords ? streams_total_ : kStreamRecords; }
  std::size_t streams_total() const noexcept { return streams_total_; }

 private:
  struct RxSetpoint {
    Setpoint sp;
    MonoTime rx;
    Reason refused{Reason::none};
  };
  struct RxCommand {
    Command cmd;
    MonoTime rx;
  };

  void handle_setpoint(const RxSetpoint& in, MonoTime now) noexcept;
  bool may_drive(const Origin& o) const noexcept;
  void bind_controller(const Origin& o) noexcept;
  void count_refusal(Reason r) noexcept;
  void handle_command(const Command& cmd, MonoTime now) noexcept;
  CommandAck apply_command(const Command& cmd, MonoTime now) noexcept;
  bool accepts_fresh_stream() const noexcept;
  bool at_rest() const noexcept { return traj_.at_rest(); }
  void reject(Reason r, MonoTime now) noexcept;
  void enter_hold(Reason r, MonoTime now) noexcept;
  void enter_stop_state(MachineState s, Reason r, MonoTime now) noexcept;
  void end_stream(Reason why) noexcept;
  void note_late_after_end(const Setpoint& sp, MonoTime rx) noexcept;
  StreamRecord* current_record() noexcept;
  void fill_status(MonoTime now) noexcept;
  std::array<double, 3> path_mm() const noexcept;

  MachineProfile profile_;
  CoreConfig cfg_;
  DriveBackend& drive_;
  StatusSink& sink_;
  Nanos servo_period_;
  Nanos status_period_;

  SpscRing<RxSetpoint> setpoint_rx_{kSetpointInbox};
  SpscRing<RxCommand> command_rx_{kCommandInbox};
  std::atomic<std::uint64_t> inbox_overflow_{0};
  std::atomic<bool> peer_alive_{true};
  std::atomic<std::int64_t> link_spread_ns_{-1};  // -1: not measured
  std::atomic<std::uint64_t> link_heartbeats_{0};  // the spread's sample count
  SpscRing<Origin> lost_rx_{16};                  // stations whose liveliness was lost

  SetpointValidator validator_;
  PlayoutBuffer playout_;
  PlayoutLatencyChooser latency_;
  Trajectory traj_;
  BacklashCompensator backlash_;
  StallCatchUp catchup_;
  bool had_output_{false};          // the previous cycle wrote targets
  std::int64_t last_target_ns_{0};  // and when they were due
  std::uint64_t stall_resyncs_{0};
  DriveFeedback fb_{};

  MachineState state_{MachineState::disabled};
  Reason reason_{Reason::none};
  bool homed_{false};
  bool feed_hold_latched_{false};
  bool peer_was_alive_{true};
  // Who drives: the writer of the running session, and the participant that
  // controls the machine (the last session's, or the first to command it).
  // Released when the station's liveliness is lost, so a restarted station
  // (a new participant) can take over.
  Origin session_origin_{};
  Origin controller_{};
  bool has_controller_{false};
  std::uint64_t seen_session_{0};
  bool spindle_on_{false};
  bool coolant_on_{false};
  double spindle_rpm_{0.0};
  double latency_s_{0.0};
  double max_tracking_error_mm_{0.0};              // outside backlash take-ups
  double max_tracking_error_incl_takeup_mm_{0.0};  // everywhere
  static constexpr Nanos kTakeupSettle{5'000'000};
  MonoTime last_takeup_{INT64_MIN / 2};
  MachinePoint c_at_now_M_{};  // path position computed last cycle for this cycle's time
  bool have_c_at_now_{false};
  std::int64_t next_status_ns_{INT64_MIN};
  std::int64_t last_now_ns_{INT64_MIN};
  MachineCounters counters_{};
  MachineStatus status_{};
  std::array<StreamRecord, kStreamRecords> streams_{};
  std::size_t streams_total_{0};
};

}  // namespace telemill::machine_site
