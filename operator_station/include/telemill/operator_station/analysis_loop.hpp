#pragma once
// The analysis loop body (thesis §5.6): latest grip -> machine space ->
// VirtualToolModel::step (speed limit, decollide, speed limit) -> setpoint to
// the output, once per machine update period. Single writer of the virtual
// tool and of the haptic<->machine map.
//
// Holding: when the grip is invalid (device fault) the tool is brought to
// rest within the machine's limits and flagged kHeld.
//
// Sessions (docs/link.md, "Sessions and recovery"): whenever the machine
// stops playing this station's session (the link is lost, the machine holds
// it, refuses its first point, or needs an operator) the tool freezes
// (kHeld) and nothing is sent. A status that describes the machine at rest
// (HOLD or READY, at_rest, sent after the machine saw this station's newest
// session) then re-anchors tool and map to the machine's reported position
// (no jump: the grip now maps onto that point, so no force spike either) and
// a new session starts from there. E-stop, faults, a machine that needs homing
// and a latched feed hold keep the tool held until an operator has acted on
// the machine; then the same rule re-anchors.

#include <array>
#include <atomic>
#include <cstdint>

#include "telemill/core/analysis.hpp"
#include "telemill/core/mapping.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/core/spsc_ring.hpp"
#include "telemill/operator_station/commands.hpp"
#include "telemill/operator_station/histogram.hpp"
#include "telemill/operator_station/seqlock.hpp"
#include "telemill/operator_station/snapshots.hpp"

namespace telemill {

class Recorder;

// Link state as the transport reports it (written by the transport thread).
struct LinkState {
  std::atomic<bool> alive{true};
  std::atomic<std::uint64_t> lost_events{0};
  std::atomic<std::uint64_t> regained_events{0};
  std::atomic<std::int64_t> regained_at_ns{0};
};

struct AnalysisStats {
  std::uint64_t steps{0};
  std::uint64_t setpoints_sent{0};
  std::uint64_t held_steps{0};
  std::uint64_t step_errors{0};  // VirtualToolModel::step returned non-ok
  std::uint64_t reanchors{0};
  std::uint64_t sessions{1};
  // Stops of this station's stream, by what told the station, and the new
  // sessions that followed them (recoveries <= holds_seen).
  std::uint64_t holds_seen{0};
  std::uint64_t holds_link{0};      // the link to the machine was lost
  std::uint64_t holds_machine{0};   // the machine reported it stopped this session
  std::uint64_t holds_refused{0};   // the machine refused the session's first point
  std::uint64_t holds_operator{0};  // the machine needs an operator (e-stop, fault, homing, feed hold)
  std::uint64_t holds_other{0};     // another station took control
  std::uint64_t anchors_refused{0};  // at-rest statuses at a point the model does not call free
  std::int64_t first_confirmed_ns{-1};  // when the machine first reported running one of this station's sessions
  std::uint64_t recoveries{0};
  std::uint64_t flag_counts[6]{};  // per LimiterFlag bit
  std::uint64_t grip_read_misses{0};
};

struct AnalysisSetup {
  std::uint32_t machine_id{1};
  std::uint64_t first_session{1};
  double period_s{1.0 / 30.0};
  bool anchor_on_first_status{false};
};

// Why the station's tool is held waiting on the machine (none while streaming).
enum class WaitCause : std::uint8_t {
  none,
  link,            // link lost: waiting for it to return and the machine to report at rest
  machine_hold,    // the machine holds: waiting for it to come to rest
  operator_action,  // the machine needs an operator: e-stop reset, fault reset, homing, feed-hold resume
  other_station     // another station controls the machine: this one observes
};

class AnalysisLoop {
 public:
  AnalysisLoop(const Clock& clock, const VirtualToolModel& model, AnalysisSetup setup, HapticMachineMap map,
               VirtualTool initial, const Seqlock<GripSnapshot>& grip, Seqlock<ToolSnapshot>& tool,
               const Seqlock<StatusSnapshot>& status, const LinkState& link, SpscRing<StationCommand>& commands,
               SetpointSink& sink, Recorder* recorder);

  // One iteration at `now`; returns its duration by the clock, ns.
  std::int64_t step(MonoTime now) noexcept;

  // Read from the loop's thread or after it stopped.
  const AnalysisStats& stats() const noexcept { return stats_; }
  const VirtualTool& tool() const noexcept { return vt_; }
  const HapticMachineMap& map() const noexcept { return map_; }
  std::uint64_t session() const noexcept { return session_; }
  // The sequence of the last setpoint sent in session() (0: none yet).
  std::uint64_t last_sequence_sent() const noexcept { return sent_in_session_ ? sequence_ : 0; }
  bool link_held() const noexcept { return link_held_.load(std::memory_order_acquire); }
  // Any thread: what the tool is waiting for, and the machine's state and
  // reason as last seen (MachineState, Reason).
  WaitCause wait_cause() const noexcept { return static_cast<WaitCause>(wait_cause_.load(std::memory_order_acquire)); }
  MachineState machine_state_seen() const noexcept {
    return static_cast<MachineState>(machine_state_seen_.load(std::memory_order_acquire));
  }
  Reason machine_reason_seen() const noexcept {
    return static_cast<Reason>(machine_reason_seen_.load(std::memory_order_acquire));
  }
  // Setpoint sent -> the machine reports it executed, on this station's clock
  // alone, less the machine's playout latency: the link's round trip plus up
  // to one status period, with no clock agreement between the hosts.
  const DurationHistogram& round_trip() const noexcept { return round_trip_; }
  // This station's participant as the machine names its controller
  // (telemill::controller_id); 0 where the transport has no such identity.
  void set_own_controller_id(std::uint64_t id) noexcept { own_id_.store(id, std::memory_order_release); }
  // Any thread: the machine rests at a point the model does not call free.
  bool anchor_refused() const noexcept { return anchor_refused_.load(std::memory_order_acquire); }
  double period_s() const noexcept { return setup_.period_s; }

 private:
  void apply_commands(const GripSnapshot& grip) noexcept;
  void publish_tool() noexcept;
  void count_flags() noexcept;
  // Looks at a new status while streaming; true when the machine no longer
  // plays this session (the cause is recorded).
  bool stream_stopped(const StatusSnapshot& st) noexcept;
  // True when st describes the machine at rest, at a point a new session may open at.
  bool anchorable(const StatusSnapshot& st) const noexcept;
  void hold_for(WaitCause cause, std::int64_t after_ns) noexcept;
  void note_round_trip(const StatusSnapshot& st) noexcept;

  const Clock& clock_;
  const VirtualToolModel& model_;
  AnalysisSetup setup_;
  HapticMachineMap map_;
  VirtualTool vt_;
  const Seqlock<GripSnapshot>& grip_;
  Seqlock<ToolSnapshot>& tool_;
  const Seqlock<StatusSnapshot>& status_;
  const LinkState& link_;
  SpscRing<StationCommand>& commands_;
  SetpointSink& sink_;
  Recorder* recorder_;

  GripSnapshot last_grip_{};
  StatusSnapshot last_status_{};
  bool clutch_{false};
  std::uint32_t anchored_epoch_{0};
  bool waiting_for_status_{false};  // re-anchor pending
  bool sent_in_session_{false};     // a setpoint of session_ has been sent
  bool confirmed_{false};           // the machine has reported running session_
  bool recovering_{false};          // the pending re-anchor follows a stop of the stream
  bool need_fresh_{false};          // anchor only on a status that saw session_
  std::atomic<std::uint64_t> own_id_{0};
  std::atomic<bool> anchor_refused_{false};
  bool yielded_{false};  // another station took control from this one
  bool other_controls(const StatusSnapshot& st) const noexcept;
  std::uint64_t last_status_count_{0};
  std::atomic<std::uint8_t> wait_cause_{0};
  std::atomic<std::uint8_t> machine_state_seen_{0};
  std::atomic<std::uint8_t> machine_reason_seen_{0};
  // Send times of the last kSentRing sequence numbers of session_.
  static constexpr std::size_t kSentRing = 1024;
  std::array<std::int64_t, kSentRing> sent_ns_{};
  std::array<std::uint64_t, kSentRing> sent_seq_{};
  std::uint64_t rtt_seen_seq_{0};
  DurationHistogram round_trip_{1'000'000, 60'000};  // 1 ms bins to 60 s
  bool open_stream_{true};          // the next setpoint opens a session: send the rest point first
  std::int64_t reanchor_after_ns_{0};
  std::uint64_t seen_regains_{0};
  std::uint64_t session_{1};
  std::uint64_t sequence_{0};
  std::atomic<bool> link_held_{false};
  AnalysisStats stats_{};
};

}  // namespace telemill
