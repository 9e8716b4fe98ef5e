#pragma once
// Messages between the operator station and the machine site, as plain value
// types. The link layer maps them to and from the IDL types; the cores and
// the tests use only these. Fixed size, no heap: they cross the 1 kHz loops.

#include <array>
#include <cstdint>
#include <string_view>

#include "telemill/core/frames.hpp"

namespace telemill {

// Who wrote a message, as the transport that delivered it vouches: a DDS
// writer's GUID (12 bytes of participant prefix, 4 of entity id). Never read
// from a payload, so a sample cannot claim another writer's origin. All zero
// means "not known" (in-process links, replay files): such messages come from
// the one local source there is.
struct Origin {
  std::array<std::uint8_t, 16> guid{};

  bool known() const noexcept {
    for (std::uint8_t b : guid) {
      if (b != 0) return true;
    }
    return false;
  }
  // Same participant (process): the setpoint and command writers of one
  // station share it.
  bool same_participant(const Origin& o) const noexcept {
    for (std::size_t i = 0; i < 12; ++i) {
      if (guid[i] != o.guid[i]) return false;
    }
    return true;
  }
  friend bool operator==(const Origin&, const Origin&) = default;
};

// A participant's 64-bit name for status and displays (FNV-1a of its 12-byte
// prefix); 0 for an unknown origin.
inline std::uint64_t controller_id(const Origin& o) noexcept {
  bool any = false;
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < 12; ++i) {
    any = any || o.guid[i] != 0;
    h = (h ^ o.guid[i]) * 1099511628211ull;
  }
  return any ? (h == 0 ? 1 : h) : 0;
}

// One point of the virtual tool's path, sent once per analysis period.
struct Setpoint {
  Origin origin{};                 // filled by the receiving transport, never sent
  std::uint32_t machine_id{0};
  std::uint64_t session_id{0};     // a new stream (station start, re-anchor) gets a new session
  std::uint64_t sequence{0};       // +1 per analysis period within a session
  std::int64_t source_time_ns{0};  // operator-station monotonic time of this point (its own clock)
  std::int64_t period_ns{0};       // analysis period the stream was planned at
  MachinePoint p_M{};              // tool tip, machine space, mm
  double spindle_rpm{0.0};
  bool spindle_on{false};
  bool coolant_on{false};
  std::uint32_t limiter_flags{0};  // LimiterFlag bits, for display at the machine side
};

enum class MachineState : std::uint8_t {
  disabled,    // drives off
  needs_home,  // position unknown: after start or after a fault that may have lost steps
  ready,       // homed, enabled, no stream
  running,     // executing a setpoint stream
  hold,        // decelerated to a stop; waiting for a fresh stream or resume
  fault,       // a fault that needs reset
  estop,       // step output stopped at once; needs an explicit reset
};

// Why a state was entered or a setpoint or command was refused.
enum class Reason : std::uint8_t {
  none = 0,
  // setpoint validation
  non_finite,
  outside_envelope,
  over_speed,
  over_accel,
  sequence_not_increasing,
  sequence_gap,
  wrong_session,
  wrong_machine,
  stale,
  bad_period,
  not_accepting_motion,
  jump_at_stream_start,
  // hold / fault causes
  stream_starved,  // next setpoint missing at its playout time
  feed_hold,
  link_lost,
  drive_fault,
  steps_lost,
  operator_estop,
  // command handling
  bad_command,
  wrong_state,
  // machine-site additions
  playout_overflow,  // accepted setpoint would not fit the playout buffer
  inside_stencil,    // the machine's own guard found the move entering the part
  foreign_writer,    // from a writer other than the one that owns the session or the machine
  control_handed_over,  // another station took control, or the controller released it
  count_                // keep last
};
constexpr std::size_t kReasonCount = static_cast<std::size_t>(Reason::count_);

enum class CommandType : std::uint8_t {
  enable,
  disable,
  home,     // zero at the reference position given in p_M (the thesis zeroes at a known reference)
  spindle,  // on = flag, speed = value (rpm)
  coolant,  // on = flag
  feed_hold,
  resume,
  reset,
  estop,
  // Control of the machine (docs/link.md, "One operator in control").
  take_control,     // flag: take it from another station (the machine holds first)
  release_control,  // the controlling station hands the machine back (it holds)
};

struct Command {
  Origin origin{};  // filled by the receiving transport, never sent
  std::uint32_t machine_id{0};
  std::uint64_t command_id{0};
  CommandType type{CommandType::disable};
  bool flag{false};
  double value{0.0};
  MachinePoint p_M{};
};

struct CommandAck {
  std::uint32_t machine_id{0};
  std::uint64_t command_id{0};
  bool accepted{false};
  Reason reason{Reason::none};
  MachineState state_after{MachineState::disabled};
};

struct MachineCounters {
  std::uint64_t received{0};
  std::uint64_t executed{0};
  std::uint64_t rejected_total{0};
  std::array<std::uint64_t, kReasonCount> rejected{};  // by Reason
  std::uint64_t holds{0};
  std::uint64_t steps_commanded{0};
  std::uint64_t steps_taken{0};
  std::uint64_t steps_lost{0};      // known only to a simulator; a real open-loop drive cannot tell
  std::uint64_t inbox_overflow{0};  // setpoints/commands dropped because the machine's inbox was full
};

struct MachineStatus {
  std::uint32_t machine_id{0};
  std::int64_t machine_time_ns{0};  // machine-site monotonic clock
  MachineState state{MachineState::disabled};
  Reason reason{Reason::none};
  MachinePoint table_p_M{};  // where the cutter really is relative to the work (simulator: after backlash)
  MachinePoint motor_p_M{};  // where the motors' step counts put it
  // Where the commanded path is: at rest, exactly the point a new stream must
  // open at (the last setpoint, or the last of the brake steps the station's
  // guard checked), free of the part by the station's own test.
  MachinePoint path_p_M{};
  std::uint64_t session_id{0};     // the session last begun (running, or the one a hold ended)
  std::uint64_t last_sequence{0};  // its last executed setpoint
  // The session of the newest setpoint from the controlling writer, whether
  // begun or refused: a station knows a status was sent after its newest
  // session arrived when this names it.
  std::uint64_t seen_session{0};
  // The controlling participant (controller_id() of its origin), 0 when none.
  std::uint64_t controller_id{0};
  std::uint32_t playout_depth{0};
  double playout_latency_s{0.0};
  double max_tracking_error_mm{0.0};
  // Filled by the machine's link, not the core: its heartbeat round trip to
  // the stations (median of the newest echoes, machine clock alone), 0 when
  // no station is alive. Needs no agreement between the hosts' clocks.
  double link_round_trip_ms{0.0};
  double spindle_rpm{0.0};
  bool spindle_on{false};
  bool coolant_on{false};
  // The path is at rest (zero velocity, nothing left to play): only a status
  // with this set describes a point a new stream may open at.
  bool at_rest{false};
  MachineCounters counters{};
};

// The link as one side measures it from the other's heartbeats (see
// telemill/link/link_quality.hpp): what a machine site needs to choose a
// playout latency that covers the link's jitter.
struct LinkQuality {
  std::uint64_t heartbeats{0};      // in the measuring window
  std::int64_t max_gap_ns{0};       // longest time between two heartbeat arrivals
  std::int64_t delay_spread_ns{0};  // max - min of (arrival - the peer's send stamp): jitter, whatever the clocks
  std::int64_t stale_after_ns{0};   // the peer counts as lost after this long without a heartbeat
};

std::string_view to_string(MachineState s);
std::string_view to_string(Reason r);
std::string_view to_string(CommandType c);

}  // namespace telemill
