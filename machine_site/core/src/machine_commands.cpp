// The machine's commands: who may give them, and what each does in which
// state (servo thread, from MachineCore::step).
#include <cmath>

#include "telemill/machine_site/machine_core.hpp"

namespace telemill::machine_site {

void MachineCore::handle_command(const Command& cmd, MonoTime now) noexcept {
  CommandAck ack;
  // E-stop and feed hold only stop the machine: they are obeyed from any
  // participant that may write commands, as a plant's stop buttons are
  // chained, and neither makes its sender the controller. Everything else
  // only from the controlling participant, or from the first to command a
  // free machine.
  const bool stops = cmd.type == CommandType::estop || cmd.type == CommandType::feed_hold;
  const bool anyone = stops || cmd.type == CommandType::take_control;
  if (!anyone && has_controller_ && !cmd.origin.same_participant(controller_) && cmd.machine_id == cfg_.machine_id) {
    count_refusal(Reason::foreign_writer);
    ack.accepted = false;
    ack.reason = Reason::foreign_writer;
  } else {
    ack = apply_command(cmd, now);
    if (ack.accepted && !has_controller_ && !stops && cmd.type != CommandType::release_control) {
      bind_controller(cmd.origin);
    }
  }
  ack.machine_id = cfg_.machine_id;
  ack.command_id = cmd.command_id;
  ack.state_after = state_;
  sink_.publish_ack(ack);
}

CommandAck MachineCore::apply_command(const Command& cmd, MonoTime now) noexcept {
  CommandAck ack;
  auto refuse = [&ack](Reason r) {
    ack.accepted = false;
    ack.reason = r;
    return ack;
  };
  auto accept = [&ack]() {
    ack.accepted = true;
    ack.reason = Reason::none;
    return ack;
  };
  if (cmd.machine_id != cfg_.machine_id) return refuse(Reason::wrong_machine);
  const bool stopped = state_ == MachineState::hold && at_rest();

  switch (cmd.type) {
    case CommandType::estop: enter_stop_state(MachineState::estop, Reason::operator_estop, now); return accept();

    case CommandType::take_control:
      if (!has_controller_ || cmd.origin.same_participant(controller_)) {
        bind_controller(cmd.origin);
        return accept();
      }
      // Only by an explicit take-over: the machine holds on the path the
      // old controller proved free, and the new one anchors where it rests.
      if (!cmd.flag) return refuse(Reason::foreign_writer);
      enter_hold(Reason::control_handed_over, now);
      bind_controller(cmd.origin);
      return accept();

    case CommandType::release_control:
      enter_hold(Reason::control_handed_over, now);
      has_controller_ = false;
      return accept();

    case CommandType::enable:
      if (state_ == MachineState::estop || state_ == MachineState::fault) return refuse(Reason::wrong_state);
      if (state_ == MachineState::disabled) {
        if (drive_.enable(true, now) != Status::ok) {
          enter_stop_state(MachineState::fault, Reason::drive_fault, now);
          return refuse(Reason::drive_fault);
        }
        state_ = homed_ ? MachineState::ready : MachineState::needs_home;
        reason_ = Reason::none;
      }
      return accept();

    case CommandType::disable:
      if (state_ == MachineState::disabled) return accept();
      if (!(state_ == MachineState::needs_home || state_ == MachineState::ready || stopped)) {
        return refuse(Reason::wrong_state);  // moving, or needs reset first
      }
      drive_.enable(false, now);
      end_stream(Reason::none);
      state_ = MachineState::disabled;
      reason_ = Reason::none;
      spindle_on_ = false;
      coolant_on_ = false;
      return accept();

    case CommandType::home: {
      if (!cmd.p_M.all_finite()) return refuse(Reason::bad_command);
      for (std::size_t i = 0; i < 3; ++i) {
        const double v = cmd.p_M[static_cast<int>(i)];
        if (v < profile_.axis[i].min_mm || v > profile_.axis[i].max_mm) return refuse(Reason::bad_command);
      }
      if (!(state_ == MachineState::needs_home || state_ == MachineState::ready || stopped)) {
        return refuse(Reason::wrong_state);
      }
      end_stream(Reason::none);
      traj_.set_idle(cmd.p_M);
      backlash_.reset(path_mm());
      catchup_.reset();
      had_output_ = false;
      std::array<double, 3> motor{};
      const std::array<double, 3> c = path_mm();
      for (std::size_t i = 0; i < 3; ++i) motor[i] = c[i] + backlash_.offset_mm()[i];
      if (drive_.home(motor, now) != Status::ok) {
        enter_stop_state(MachineState::fault, Reason::drive_fault, now);
        return refuse(Reason::drive_fault);
      }
      homed_ = true;
      state_ = MachineState::ready;
      reason_ = Reason::none;
      max_tracking_error_mm_ = 0.0;
      max_tracking_error_incl_takeup_mm_ = 0.0;
      have_c_at_now_ = false;
      return accept();
    }

    case CommandType::spindle:
      if (!std::isfinite(cmd.value) || cmd.value < 0.0 || cmd.value > profile_.spindle_max_rpm) {
        return refuse(Reason::bad_command);
      }
      if (state_ == MachineState::disabled || state_ == MachineState::estop || state_ == MachineState::fault) {
        return refuse(Reason::wrong_state);
      }
      spindle_on_ = cmd.flag;
      spindle_rpm_ = cmd.value;
      return accept();

    case CommandType::coolant:
      if (state_ == MachineState::disabled || state_ == MachineState::estop || state_ == MachineState::fault) {
        return refuse(Reason::wrong_state);
      }
      coolant_on_ = cmd.flag;
      return accept();

    case CommandType::feed_hold:
      if (!(state_ == MachineState::running || state_ == MachineState::hold || state_ == MachineState::ready)) {
        return refuse(Reason::wrong_state);
      }
      feed_hold_latched_ = true;
      enter_hold(Reason::feed_hold, now);
      return accept();

    case CommandType::resume:
      if (state_ == MachineState::ready) {
        feed_hold_latched_ = false;
        return accept();
      }
      if (!stopped) return refuse(Reason::wrong_state);
      feed_hold_latched_ = false;
      state_ = MachineState::ready;
      reason_ = Reason::none;
      return accept();

    case CommandType::reset:
      if (state_ == MachineState::fault) {
        if (drive_.enable(true, now) != Status::ok) return refuse(Reason::drive_fault);
        state_ = MachineState::needs_home;
        reason_ = Reason::none;
        return accept();
      }
      if (state_ == MachineState::estop) {
        drive_.enable(false, now);
        state_ = MachineState::disabled;
        reason_ = Reason::none;
        return accept();
      }
      if (stopped) {
        feed_hold_latched_ = false;
        state_ = MachineState::ready;
        reason_ = Reason::none;
        return accept();
      }
      return refuse(Reason::wrong_state);
  }
  return refuse(Reason::bad_command);  // a type byte outside the enum
}

}  // namespace telemill::machine_site
