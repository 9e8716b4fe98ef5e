#include "telemill/link/convert.hpp"

#include <cmath>

namespace telemill::link {

namespace {

constexpr std::uint8_t kMachineStateMax = static_cast<std::uint8_t>(MachineState::estop);
constexpr std::uint8_t kCommandTypeMax = static_cast<std::uint8_t>(CommandType::release_control);

bool finite(double v) {
  return std::isfinite(v);
}
bool finite(const telemill_idl::Vec3Mm& v) {
  return finite(v.x()) && finite(v.y()) && finite(v.z());
}

telemill_idl::Vec3Mm wire_point(const MachinePoint& p) {
  telemill_idl::Vec3Mm v;
  v.x(p.x());
  v.y(p.y());
  v.z(p.z());
  return v;
}
MachinePoint core_point(const telemill_idl::Vec3Mm& v) {
  return MachinePoint(v.x(), v.y(), v.z());
}

bool valid_state(std::uint8_t s) {
  return s <= kMachineStateMax;
}
bool valid_reason(std::uint8_t r) {
  return r < kReasonCount;
}

}  // namespace

std::string_view to_string(WireError e) {
  switch (e) {
    case WireError::none: return "none";
    case WireError::bad_count: return "redundancy count out of range";
    case WireError::bad_enum: return "enum value out of range";
    case WireError::non_finite: return "non-finite number";
    case WireError::bad_period: return "period not positive";
    case WireError::bad_order: return "sequence numbers not increasing within a sample";
    case WireError::negative_value: return "negative value where none is allowed";
    case WireError::wrong_machine: return "machine id of another machine";
  }
  return "unknown";
}

// ---- setpoints ----

void to_wire(const Setpoint& sp, std::int64_t write_time_ns, telemill_idl::SetpointPoint& out) {
  out.seq_no(sp.sequence);
  out.source_time_ns(sp.source_time_ns);
  out.period_ns(sp.period_ns);
  out.write_time_ns(write_time_ns);
  out.p_M(wire_point(sp.p_M));
  out.spindle_rpm(sp.spindle_rpm);
  out.spindle_on(sp.spindle_on);
  out.coolant_on(sp.coolant_on);
  out.limiter_flags(sp.limiter_flags);
}

WireError from_wire(const telemill_idl::SetpointPoint& in, std::uint32_t machine_id, std::uint64_t session_id,
                    Setpoint& out) {
  if (!finite(in.p_M()) || !finite(in.spindle_rpm())) return WireError::non_finite;
  if (in.period_ns() <= 0) return WireError::bad_period;
  if (in.spindle_rpm() < 0.0) return WireError::negative_value;
  Setpoint sp;
  sp.machine_id = machine_id;
  sp.session_id = session_id;
  sp.sequence = in.seq_no();
  sp.source_time_ns = in.source_time_ns();
  sp.period_ns = in.period_ns();
  sp.p_M = core_point(in.p_M());
  sp.spindle_rpm = in.spindle_rpm();
  sp.spindle_on = in.spindle_on();
  sp.coolant_on = in.coolant_on();
  sp.limiter_flags = in.limiter_flags();
  out = sp;
  return WireError::none;
}

WireError check_batch(const telemill_idl::SetpointBatch& b, std::uint32_t expected_machine_id) {
  if (b.machine_id() != expected_machine_id) return WireError::wrong_machine;
  if (b.count() == 0 || b.count() > kHistoryMax) return WireError::bad_count;
  Setpoint scratch;
  for (std::size_t i = 0; i < b.count(); ++i) {
    const auto& p = b.history()[i];
    const WireError e = from_wire(p, b.machine_id(), b.session_id(), scratch);
    if (e != WireError::none) return e;
    if (i > 0 && p.seq_no() <= b.history()[i - 1].seq_no()) return WireError::bad_order;
  }
  return WireError::none;
}

// ---- status ----

void to_wire(const MachineStatus& st, telemill_idl::MachineStatusWire& out) {
  out.machine_id(st.machine_id);
  out.machine_time_ns(st.machine_time_ns);
  out.state(static_cast<std::uint8_t>(st.state));
  out.reason(static_cast<std::uint8_t>(st.reason));
  out.table_p_M(wire_point(st.table_p_M));
  out.motor_p_M(wire_point(st.motor_p_M));
  out.path_p_M(wire_point(st.path_p_M));
  out.session_id(st.session_id);
  out.last_sequence(st.last_sequence);
  out.seen_session(st.seen_session);
  out.controller_id(st.controller_id);
  out.playout_depth(st.playout_depth);
  out.playout_latency_s(st.playout_latency_s);
  out.max_tracking_error_mm(st.max_tracking_error_mm);
  out.link_round_trip_ms(st.link_round_trip_ms);
  out.spindle_rpm(st.spindle_rpm);
  out.spindle_on(st.spindle_on);
  out.coolant_on(st.coolant_on);
  out.at_rest(st.at_rest);
  auto& c = out.counters();
  c.received(st.counters.received);
  c.executed(st.counters.executed);
  c.rejected_total(st.counters.rejected_total);
  c.rejected().fill(0);
  for (std::size_t i = 0; i < kReasonCount; ++i) c.rejected()[i] = st.counters.rejected[i];
  c.holds(st.counters.holds);
  c.steps_commanded(st.counters.steps_commanded);
  c.steps_taken(st.counters.steps_taken);
  c.steps_lost(st.counters.steps_lost);
  c.inbox_overflow(st.counters.inbox_overflow);
}

WireError from_wire(const telemill_idl::MachineStatusWire& in, std::uint32_t expected_machine_id, MachineStatus& out) {
  if (in.machine_id() != expected_machine_id) return WireError::wrong_machine;
  if (!valid_state(in.state()) || !valid_reason(in.reason())) return WireError::bad_enum;
  if (!finite(in.table_p_M()) || !finite(in.motor_p_M()) || !finite(in.path_p_M()) || !finite(in.playout_latency_s()) ||
      !finite(in.max_tracking_error_mm()) || !finite(in.link_round_trip_ms()) || !finite(in.spindle_rpm())) {
    return WireError::non_finite;
  }
  if (in.playout_latency_s() < 0.0 || in.max_tracking_error_mm() < 0.0 || in.link_round_trip_ms() < 0.0 ||
      in.spindle_rpm() < 0.0) {
    return WireError::negative_value;
  }
  MachineStatus st;
  st.machine_id = in.machine_id();
  st.machine_time_ns = in.machine_time_ns();
  st.state = static_cast<MachineState>(in.state());
  st.reason = static_cast<Reason>(in.reason());
  st.table_p_M = core_point(in.table_p_M());
  st.motor_p_M = core_point(in.motor_p_M());
  st.path_p_M = core_point(in.path_p_M());
  st.session_id = in.session_id();
  st.last_sequence = in.last_sequence();
  st.seen_session = in.seen_session();
  st.controller_id = in.controller_id();
  st.playout_depth = in.playout_depth();
  st.playout_latency_s = in.playout_latency_s();
  st.max_tracking_error_mm = in.max_tracking_error_mm();
  st.link_round_trip_ms = in.link_round_trip_ms();
  st.spindle_rpm = in.spindle_rpm();
  st.spindle_on = in.spindle_on();
  st.coolant_on = in.coolant_on();
  st.at_rest = in.at_rest();
  const auto& c = in.counters();
  st.counters.received = c.received();
  st.counters.executed = c.executed();
  st.counters.rejected_total = c.rejected_total();
  // Slots beyond this build's Reasons come from a newer peer: not shown here.
  for (std::size_t i = 0; i < kReasonCount; ++i) st.counters.rejected[i] = c.rejected()[i];
  st.counters.holds = c.holds();
  st.counters.steps_commanded = c.steps_commanded();
  st.counters.steps_taken = c.steps_taken();
  st.counters.steps_lost = c.steps_lost();
  st.counters.inbox_overflow = c.inbox_overflow();
  out = st;
  return WireError::none;
}

// ---- commands ----

void to_wire(const Command& c, telemill_idl::CommandWire& out) {
  out.machine_id(c.machine_id);
  out.command_id(c.command_id);
  out.type(static_cast<std::uint8_t>(c.type));
  out.flag(c.flag);
  out.value(c.value);
  out.p_M(wire_point(c.p_M));
}

WireError from_wire(const telemill_idl::CommandWire& in, std::uint32_t expected_machine_id, Command& out) {
  if (in.machine_id() != expected_machine_id) return WireError::wrong_machine;
  if (in.type() > kCommandTypeMax) return WireError::bad_enum;
  if (!finite(in.value()) || !finite(in.p_M())) return WireError::non_finite;
  Command c;
  c.machine_id = in.machine_id();
  c.command_id = in.command_id();
  c.type = static_cast<CommandType>(in.type());
  c.flag = in.flag();
  c.value = in.value();
  c.p_M = core_point(in.p_M());
  out = c;
  return WireError::none;
}

void to_wire(const CommandAck& a, telemill_idl::CommandAckWire& out) {
  out.machine_id(a.machine_id);
  out.command_id(a.command_id);
  out.accepted(a.accepted);
  out.reason(static_cast<std::uint8_t>(a.reason));
  out.state_after(static_cast<std::uint8_t>(a.state_after));
}

WireError from_wire(const telemill_idl::CommandAckWire& in, std::uint32_t expected_machine_id, CommandAck& out) {
  if (in.machine_id() != expected_machine_id) return WireError::wrong_machine;
  if (!valid_reason(in.reason()) || !valid_state(in.state_after())) return WireError::bad_enum;
  CommandAck a;
  a.machine_id = in.machine_id();
  a.command_id = in.command_id();
  a.accepted = in.accepted();
  a.reason = static_cast<Reason>(in.reason());
  a.state_after = static_cast<MachineState>(in.state_after());
  out = a;
  return WireError::none;
}

}  // namespace telemill::link
