#include "telemill/operator_station/loopback_mill.hpp"

#include <cmath>
#include <stdexcept>

namespace telemill {

LoopbackMill::LoopbackMill(const MachineProfile& machine, std::uint32_t delay_periods)
    : v_max_mm_s_(machine.max_speed_mm_s()), delay_(delay_periods) {
  if (delay_periods >= ring_.size()) {
    throw std::invalid_argument("loopback mill: delay_periods must be < " + std::to_string(ring_.size()));
  }
  status_.state = MachineState::ready;
  status_.at_rest = true;
}

void LoopbackMill::send_setpoint(const Setpoint& sp) noexcept {
  ++status_.counters.received;
  if (sp.session_id != session_) {
    session_ = sp.session_id;
    have_prev_ = false;
    n_ = 0;
  }
  if (have_prev_ && sp.period_ns > 0) {
    // The proxy contract's speed bound, per axis, with a rounding margin.
    const double T = static_cast<double>(sp.period_ns) * 1e-9;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(sp.p_M[i] - prev_.p_M[i]) > v_max_mm_s_[i] * T * (1.0 + 1e-6) + 1e-9) {
        ++speed_violations_;
        ++status_.counters.rejected_total;
        break;
      }
    }
  }
  prev_ = sp;
  have_prev_ = true;
  ring_[n_ % ring_.size()] = sp.p_M;
  const std::uint64_t played = n_ >= delay_ ? n_ - delay_ : 0;
  ++n_;
  ++status_.counters.executed;
  status_.machine_id = sp.machine_id;
  status_.state = MachineState::running;
  status_.reason = Reason::none;
  status_.motor_p_M = ring_[played % ring_.size()];
  status_.table_p_M = status_.motor_p_M;
  status_.session_id = sp.session_id;
  status_.seen_session = sp.session_id;
  status_.last_sequence = sp.sequence;
  status_.at_rest = false;
  quiet_reports_ = 0;
  status_.spindle_on = sp.spindle_on;
  status_.spindle_rpm = sp.spindle_rpm;
  status_.coolant_on = sp.coolant_on;
  report();
}

void LoopbackMill::publish_status() noexcept {
  if (have_prev_ && ++quiet_reports_ >= 2 && !status_.at_rest) {
    status_.state = MachineState::hold;
    status_.reason = Reason::stream_starved;
    status_.motor_p_M = prev_.p_M;
    status_.table_p_M = prev_.p_M;
    status_.at_rest = true;
  }
  report();
}

void LoopbackMill::report() noexcept {
  if (inbox_ != nullptr && clock_ != nullptr) {
    const MonoTime now = clock_->now();
    status_.machine_time_ns = now.ns;
    inbox_->on_status(status_, now);
  }
}

void LoopbackMill::send_command(const Command& cmd) noexcept {
  ++commands_;
  if (inbox_ != nullptr && clock_ != nullptr) {
    CommandAck ack{};
    ack.machine_id = cmd.machine_id;
    ack.command_id = cmd.command_id;
    ack.accepted = true;
    ack.state_after = status_.state;
    inbox_->on_ack(ack, clock_->now());
  }
}

}  // namespace telemill
