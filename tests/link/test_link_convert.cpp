// Wire conversion (round trips and every validation refusal) and the guarded
// decoders of short, long and malformed payloads.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"

using namespace telemill;
using namespace telemill::link;
using namespace std::chrono_literals;

// ------------------------------------------------------------- conversion

TEST(LinkConvert, StatusRoundTripsEveryField) {
  MachineStatus st;
  st.machine_id = 7;
  st.machine_time_ns = 123456789;
  st.state = MachineState::hold;
  st.reason = Reason::stream_starved;
  st.table_p_M = MachinePoint(1.5, -2.25, 3.125);
  st.motor_p_M = MachinePoint(1.625, -2.0, 3.0);
  st.session_id = 99;
  st.last_sequence = 12345;
  st.playout_depth = 12;
  st.playout_latency_s = 0.25;
  st.max_tracking_error_mm = 0.0125;
  st.link_round_trip_ms = 0.375;
  st.spindle_rpm = 2800;
  st.spindle_on = true;
  st.coolant_on = true;
  st.counters.received = 1;
  st.counters.executed = 2;
  st.counters.rejected_total = 3;
  for (std::size_t i = 0; i < kReasonCount; ++i) st.counters.rejected[i] = 100 + i;
  st.counters.holds = 4;
  st.counters.steps_commanded = 5;
  st.counters.steps_taken = 6;
  st.counters.steps_lost = 7;
  telemill_idl::MachineStatusWire w;
  to_wire(st, w);
  MachineStatus back;
  ASSERT_EQ(from_wire(w, 7, back), WireError::none);
  EXPECT_EQ(back.machine_time_ns, st.machine_time_ns);
  EXPECT_EQ(back.state, st.state);
  EXPECT_EQ(back.reason, st.reason);
  EXPECT_EQ(back.table_p_M, st.table_p_M);
  EXPECT_EQ(back.motor_p_M, st.motor_p_M);
  EXPECT_EQ(back.session_id, 99u);
  EXPECT_EQ(back.last_sequence, 12345u);
  EXPECT_EQ(back.playout_depth, 12u);
  EXPECT_EQ(back.playout_latency_s, 0.25);
  EXPECT_EQ(back.max_tracking_error_mm, 0.0125);
  EXPECT_EQ(back.link_round_trip_ms, 0.375);
  EXPECT_EQ(back.spindle_rpm, 2800);
  EXPECT_TRUE(back.spindle_on);
  EXPECT_TRUE(back.coolant_on);
  EXPECT_EQ(back.counters.rejected, st.counters.rejected);
  EXPECT_EQ(back.counters.steps_lost, 7u);
  EXPECT_EQ(from_wire(w, 8, back), WireError::wrong_machine);
  w.state(200);
  EXPECT_EQ(from_wire(w, 7, back), WireError::bad_enum);
  w.state(0);
  w.reason(static_cast<std::uint8_t>(kReasonCount));
  EXPECT_EQ(from_wire(w, 7, back), WireError::bad_enum);
  w.reason(0);
  w.link_round_trip_ms(-1.0);
  EXPECT_EQ(from_wire(w, 7, back), WireError::negative_value);
  w.link_round_trip_ms(std::numeric_limits<double>::infinity());
  EXPECT_EQ(from_wire(w, 7, back), WireError::non_finite);
  w.link_round_trip_ms(0.375);
  w.table_p_M().y(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(from_wire(w, 7, back), WireError::non_finite);
}

TEST(LinkConvert, CommandAndAckValidation) {
  Command c;
  c.machine_id = 3;
  c.command_id = 42;
  c.type = CommandType::home;
  c.flag = true;
  c.value = 1.5;
  c.p_M = MachinePoint(1, 2, 3);
  telemill_idl::CommandWire w;
  to_wire(c, w);
  Command back;
  ASSERT_EQ(from_wire(w, 3, back), WireError::none);
  EXPECT_EQ(back.command_id, 42u);
  EXPECT_EQ(back.type, CommandType::home);
  EXPECT_EQ(back.p_M, c.p_M);
  w.type(static_cast<std::uint8_t>(CommandType::release_control) + 1);
  EXPECT_EQ(from_wire(w, 3, back), WireError::bad_enum);
  EXPECT_EQ(back.type, CommandType::home);  // untouched on error

  CommandAck a{3, 42, false, Reason::wrong_state, MachineState::needs_home};
  telemill_idl::CommandAckWire aw;
  to_wire(a, aw);
  CommandAck ab;
  ASSERT_EQ(from_wire(aw, 3, ab), WireError::none);
  EXPECT_EQ(ab.reason, Reason::wrong_state);
  EXPECT_EQ(ab.state_after, MachineState::needs_home);
  aw.state_after(7);
  EXPECT_EQ(from_wire(aw, 3, ab), WireError::bad_enum);
}

TEST(LinkConvert, BatchValidation) {
  telemill_idl::SetpointBatch b;
  b.machine_id(1);
  b.session_id(5);
  b.count(3);
  for (std::size_t i = 0; i < 3; ++i) {
    Setpoint sp;
    sp.sequence = 10 + i;
    sp.period_ns = 1'000'000;
    to_wire(sp, 0, b.history()[i]);
  }
  EXPECT_EQ(check_batch(b, 1), WireError::none);
  EXPECT_EQ(check_batch(b, 2), WireError::wrong_machine);
  b.count(0);
  EXPECT_EQ(check_batch(b, 1), WireError::bad_count);
  b.count(17);
  EXPECT_EQ(check_batch(b, 1), WireError::bad_count);
  b.count(3);
  b.history()[1].seq_no(10);
  EXPECT_EQ(check_batch(b, 1), WireError::bad_order);
  b.history()[1].seq_no(11);
  b.history()[2].period_ns(0);
  EXPECT_EQ(check_batch(b, 1), WireError::bad_period);
  b.history()[2].period_ns(1);
  b.history()[2].spindle_rpm(std::numeric_limits<double>::infinity());
  EXPECT_EQ(check_batch(b, 1), WireError::non_finite);
}

// ------------------------------------------------------- guarded decoding

namespace {
std::vector<std::uint8_t> encode(telemill_idl::SetpointBatch& b) {
  GuardedSetpointBatchType t;
  eprosima::fastrtps::rtps::SerializedPayload_t p(t.m_typeSize);
  EXPECT_TRUE(t.serialize(&b, &p));
  return std::vector<std::uint8_t>(p.data, p.data + p.length);
}
}  // namespace

TEST(LinkGuarded, EncodedLengthMatchesWhatTheWriterProduces) {
  telemill_idl::SetpointBatch b;
  b.count(1);
  const auto bytes = encode(b);
  EXPECT_EQ(bytes.size(), GuardedSetpointBatchType::encoded_length());
  GuardedSetpointBatchType t;
  telemill_idl::SetpointBatch out;
  EXPECT_TRUE(decode_payload(t, bytes.data(), static_cast<std::uint32_t>(bytes.size()), out));
  EXPECT_EQ(out.count(), 1);
}

TEST(LinkGuarded, MalformedPayloadsAreRefusedNotThrown) {
  telemill_idl::SetpointBatch b;
  b.count(2);
  auto bytes = encode(b);
  GuardedSetpointBatchType t;
  telemill_idl::SetpointBatch out;
  // short, long, empty
  EXPECT_FALSE(decode_payload(t, bytes.data(), 10, out));
  std::vector<std::uint8_t> longer(bytes);
  longer.resize(bytes.size() + 64, 0xAB);
  EXPECT_FALSE(decode_payload(t, longer.data(), static_cast<std::uint32_t>(longer.size()), out));
  EXPECT_FALSE(decode_payload(t, bytes.data(), 0, out));
  // a boolean byte that is neither 0 nor 1: the generated decoder throws
  // BadParamException here, which 2.9.1's generated code does not catch.
  telemill_idl::SetpointBatch probe;
  probe.count(1);
  probe.history()[0].spindle_on(true);
  const auto with_true = encode(probe);
  probe.history()[0].spindle_on(false);
  const auto with_false = encode(probe);
  std::size_t at = with_true.size();
  for (std::size_t i = 0; i < with_true.size(); ++i) {
    if (with_true[i] != with_false[i]) at = i;
  }
  ASSERT_LT(at, with_true.size());
  auto bad_bool = with_true;
  bad_bool[at] = 7;
  EXPECT_FALSE(decode_payload(t, bad_bool.data(), static_cast<std::uint32_t>(bad_bool.size()), out));
  // unknown encapsulation
  auto bad_encap = bytes;
  bad_encap[1] = 0x55;
  EXPECT_FALSE(decode_payload(t, bad_encap.data(), static_cast<std::uint32_t>(bad_encap.size()), out));
  EXPECT_GE(t.refused(), 5u);
}
