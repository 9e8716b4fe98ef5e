#include "telemill/core/messages.hpp"

namespace telemill {

std::string_view to_string(MachineState s) {
  switch (s) {
    case MachineState::disabled: return "DISABLED";
    case MachineState::needs_home: return "NEEDS_HOME";
    case MachineState::ready: return "READY";
    case MachineState::running: return "RUNNING";
    case MachineState::hold: return "HOLD";
    case MachineState::fault: return "FAULT";
    case MachineState::estop: return "ESTOP";
  }
  return "UNKNOWN";
}

std::string_view to_string(Reason r) {
  switch (r) {
    case Reason::none: return "none";
    case Reason::non_finite: return "non-finite value";
    case Reason::outside_envelope: return "outside envelope";
    case Reason::over_speed: return "step beyond v_max*T";
    case Reason::over_accel: return "second difference beyond a_max*T^2";
    case Reason::sequence_not_increasing: return "sequence repeated or backwards";
    case Reason::sequence_gap: return "sequence gap";
    case Reason::wrong_session: return "wrong session";
    case Reason::wrong_machine: return "wrong machine id";
    case Reason::stale: return "stale setpoint";
    case Reason::bad_period: return "bad period";
    case Reason::not_accepting_motion: return "state does not accept motion";
    case Reason::jump_at_stream_start: return "stream does not start at the machine position";
    case Reason::stream_starved: return "setpoint missing at playout time";
    case Reason::feed_hold: return "feed hold";
    case Reason::link_lost: return "link lost";
    case Reason::drive_fault: return "drive fault";
    case Reason::steps_lost: return "steps lost";
    case Reason::operator_estop: return "e-stop";
    case Reason::bad_command: return "bad command";
    case Reason::wrong_state: return "wrong state for command";
    case Reason::playout_overflow: return "playout buffer full";
    case Reason::inside_stencil: return "move enters the part (machine guard)";
    case Reason::foreign_writer: return "from a writer that does not own the session";
    case Reason::control_handed_over: return "control handed over";
    case Reason::count_: break;
  }
  return "unknown";
}

std::string_view to_string(CommandType c) {
  switch (c) {
    case CommandType::enable: return "enable";
    case CommandType::disable: return "disable";
    case CommandType::home: return "home";
    case CommandType::spindle: return "spindle";
    case CommandType::coolant: return "coolant";
    case CommandType::feed_hold: return "feed_hold";
    case CommandType::resume: return "resume";
    case CommandType::reset: return "reset";
    case CommandType::estop: return "estop";
    case CommandType::take_control: return "take_control";
    case CommandType::release_control: return "release_control";
  }
  return "unknown";
}

}  // namespace telemill
