// Who may drive: a running session belongs to the writer that opened it,
// and the machine to the participant that controls it. A stranger's sample
// or command can neither move nor hold the machine; an e-stop is obeyed from
// anyone; the controller is released when its liveliness is lost.

#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

const MachinePoint kHome(10.0, 10.0, 10.0);
constexpr std::int64_t kPeriodNs = 33'333'333;

Origin writer(std::uint8_t participant, std::uint8_t entity = 1) {
  Origin o;
  o.guid[0] = participant;
  o.guid[15] = entity;
  return o;
}

// The station's setpoint writer (participant 1, entity 1) and command writer (participant 1, entity 2).
const Origin kStation = writer(1, 1);
const Origin kStationCommands = writer(1, 2);
const Origin kStranger = writer(2, 1);

Setpoint sp_at(const Origin& o, std::uint64_t session, std::uint64_t seq, const MachinePoint& p) {
  Setpoint s = stream_setpoint(seq - 1, kPeriodNs, p, 5'000'000'000, 1, session);
  s.origin = o;
  return s;
}

CommandAck command_from(Harness& h, const Origin& o, CommandType type, MachinePoint p = {}, bool flag = false,
                        double value = 0.0) {
  static std::uint64_t id = 1000;
  Command c;
  c.origin = o;
  c.machine_id = 1;
  c.command_id = ++id;
  c.type = type;
  c.p_M = p;
  c.flag = flag;
  c.value = value;
  const std::size_t before = h.sink().acks.size();
  h.inbox().on_command(c, h.now());
  h.tick();
  EXPECT_EQ(h.sink().acks.size(), before + 1);
  return h.sink().acks.back();
}

// The station enables and homes from its command writer, then streams a slow
// move in +x from its setpoint writer; `interleave(k)` runs before each point.
template <typename F>
void stream_with(Harness& h, std::uint64_t session, int points, F&& interleave) {
  ASSERT_TRUE(command_from(h, kStationCommands, CommandType::enable).accepted);
  ASSERT_TRUE(command_from(h, kStationCommands, CommandType::home, kHome).accepted);
  MachinePoint p = kHome;
  const MonoTime t0 = h.now();
  for (int k = 1; k <= points; ++k) {
    const MonoTime rx = t0 + Nanos{static_cast<std::int64_t>(k - 1) * kPeriodNs};
    while (h.now() < rx) h.tick();
    interleave(k, p);
    h.inbox().on_setpoint(sp_at(kStation, session, static_cast<std::uint64_t>(k), p), rx);
    p = p + MachineVec(0.01, 0.0, 0.0);
  }
}

TEST(Ownership, AForeignSessionNeitherHoldsNorMovesTheMachine) {
  Harness h(sherline());
  stream_with(h, 7, 90, [&](int k, const MachinePoint& p) {
    // A stranger's well-formed batch with another session, at the live point.
    if (k == 30) h.inbox().on_setpoint(sp_at(kStranger, 99, 1, p), h.now());
  });
  h.run_for(1.0);
  EXPECT_EQ(h.rejected(Reason::foreign_writer), 1u);
  EXPECT_EQ(h.counters().holds, 1u) << "only the stream's own end (starved) may hold";
  EXPECT_EQ(h.core().status().reason, Reason::stream_starved);
  EXPECT_EQ(h.counters().executed, 90u);
  EXPECT_EQ(h.core().status().session_id, 7u);
}

TEST(Ownership, AStrangerWithTheLiveSessionIdIsRefusedToo) {
  Harness h(sherline());
  stream_with(h, 7, 60, [&](int k, const MachinePoint& p) {
    // The live session id, a sequence far ahead, a point 4 mm down.
    if (k == 20) h.inbox().on_setpoint(sp_at(kStranger, 7, 1020, p - MachineVec(0, 0, 4.0)), h.now());
  });
  h.run_for(1.0);
  EXPECT_EQ(h.rejected(Reason::foreign_writer), 1u);
  EXPECT_EQ(h.rejected_total_except(Reason::foreign_writer), 0u);
  EXPECT_EQ(h.counters().executed, 60u);
  EXPECT_NEAR(h.core().commanded_p_M().z(), kHome.z(), 1e-9);
}

TEST(Ownership, OnlyTheControllerCommandsButAnyoneMayEstop) {
  Harness h(sherline());
  stream_with(h, 7, 30, [](int, const MachinePoint&) {});
  h.run_for(0.2);
  for (CommandType t : {CommandType::reset, CommandType::disable, CommandType::resume, CommandType::coolant,
                        CommandType::enable, CommandType::release_control}) {
    const CommandAck a = command_from(h, kStranger, t, {}, true);
    EXPECT_FALSE(a.accepted) << to_string(t);
    EXPECT_EQ(a.reason, Reason::foreign_writer) << to_string(t);
  }
  EXPECT_FALSE(command_from(h, kStranger, CommandType::spindle, {}, true, 2800.0).accepted);
  EXPECT_FALSE(command_from(h, kStranger, CommandType::home, MachinePoint(40, 20, 20)).accepted);
  EXPECT_EQ(h.core().state(), MachineState::running);
  EXPECT_FALSE(h.core().status().spindle_on);
  // The station's own commands still work.
  EXPECT_TRUE(command_from(h, kStationCommands, CommandType::coolant, {}, true).accepted);
  // E-stops are chained: any participant's stops the machine.
  EXPECT_TRUE(command_from(h, kStranger, CommandType::estop).accepted);
  EXPECT_EQ(h.core().state(), MachineState::estop);
}

TEST(Ownership, ALostControllerIsReleasedForTheNextStation) {
  Harness h(sherline());
  stream_with(h, 7, 30, [](int, const MachinePoint&) {});
  h.run_for(0.2);
  EXPECT_FALSE(command_from(h, kStranger, CommandType::resume).accepted);
  h.inbox().on_peer_alive(false, h.now());
  h.run_for(1.0);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  h.inbox().on_peer_alive(true, h.now());
  h.tick();
  // A restarted station is a new participant: it may now open a session at
  // the point the machine rests at, and from then on it is the controller.
  const MachinePoint here = h.core().commanded_p_M();
  h.inbox().on_setpoint(sp_at(kStranger, 8, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::running);
  EXPECT_FALSE(command_from(h, kStationCommands, CommandType::disable).accepted);
  EXPECT_EQ(h.core().status().controller_id, controller_id(kStranger));
}

TEST(Ownership, AStreamsLatePointsCannotReopenItAfterAHold) {
  Harness h(sherline());
  stream_with(h, 7, 30, [](int, const MachinePoint&) {});
  h.run_for(1.0);  // starved: HOLD at rest
  ASSERT_EQ(h.core().state(), MachineState::hold);
  ASSERT_TRUE(h.core().status().at_rest);
  const MachinePoint here = h.core().commanded_p_M();
  // A late point of the ended session, exactly where the machine rests.
  h.inbox().on_setpoint(sp_at(kStation, 7, 31, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_EQ(h.rejected(Reason::wrong_session), 1u);
  EXPECT_EQ(h.core().status().seen_session, 7u);
  h.inbox().on_setpoint(sp_at(kStation, 8, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::running);
  EXPECT_EQ(h.core().status().seen_session, 8u);
}

TEST(Ownership, ATakeOverHoldsTheMachineAndTheNewControllerStartsWhereItRests) {
  Harness h(sherline());
  stream_with(h, 7, 30, [](int, const MachinePoint&) {});
  ASSERT_EQ(h.core().state(), MachineState::running);
  EXPECT_EQ(h.core().status().controller_id, controller_id(kStation));
  // Asking is not taking: without the take-over flag the request is refused.
  EXPECT_FALSE(command_from(h, kStranger, CommandType::take_control).accepted);
  EXPECT_EQ(h.core().state(), MachineState::running);
  const CommandAck a = command_from(h, kStranger, CommandType::take_control, {}, true);
  EXPECT_TRUE(a.accepted);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_EQ(h.core().status().reason, Reason::control_handed_over);
  EXPECT_EQ(h.core().status().controller_id, controller_id(kStranger));
  h.run_for(0.5);
  ASSERT_TRUE(h.core().status().at_rest);
  // The old controller now observes: its points and commands are refused.
  const MachinePoint here = h.core().commanded_p_M();
  h.inbox().on_setpoint(sp_at(kStation, 8, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_FALSE(command_from(h, kStationCommands, CommandType::resume).accepted);
  // The new one opens its session where the machine rests.
  h.inbox().on_setpoint(sp_at(kStranger, 9, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::running);
  EXPECT_EQ(h.core().status().session_id, 9u);
  EXPECT_EQ(h.rejected(Reason::jump_at_stream_start), 0u);
}

TEST(Ownership, AnyoneMayFeedHoldButOnlyTheControllerResumes) {
  Harness h(sherline());
  stream_with(h, 7, 30, [](int, const MachinePoint&) {});
  ASSERT_EQ(h.core().state(), MachineState::running);
  // A hold only stops the machine, like an e-stop: obeyed from a stranger.
  const CommandAck hold = command_from(h, kStranger, CommandType::feed_hold);
  EXPECT_TRUE(hold.accepted);
  EXPECT_EQ(hold.state_after, MachineState::hold);
  EXPECT_EQ(h.core().status().reason, Reason::feed_hold);
  EXPECT_EQ(h.rejected(Reason::foreign_writer), 0u);
  // It does not make the stranger the controller.
  EXPECT_EQ(h.core().status().controller_id, controller_id(kStation));
  h.run_for(0.5);
  ASSERT_TRUE(h.core().status().at_rest);
  // Resuming moves the machine again: only the controller may.
  const CommandAck r = command_from(h, kStranger, CommandType::resume);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.reason, Reason::foreign_writer);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_FALSE(command_from(h, kStranger, CommandType::reset).accepted);
  EXPECT_TRUE(command_from(h, kStationCommands, CommandType::resume).accepted);
  EXPECT_EQ(h.core().state(), MachineState::ready);
}

TEST(Ownership, AHoldOnAFreeMachineLeavesItFree) {
  Harness h(sherline());
  // Enabled and homed by the station, which then hands the machine back.
  ASSERT_TRUE(command_from(h, kStationCommands, CommandType::enable).accepted);
  ASSERT_TRUE(command_from(h, kStationCommands, CommandType::home, kHome).accepted);
  ASSERT_TRUE(command_from(h, kStationCommands, CommandType::release_control).accepted);
  ASSERT_EQ(h.core().status().controller_id, 0u);
  EXPECT_TRUE(command_from(h, kStranger, CommandType::feed_hold).accepted);
  EXPECT_EQ(h.core().status().controller_id, 0u) << "a hold claims nothing";
  EXPECT_TRUE(command_from(h, kStranger, CommandType::estop).accepted);
  EXPECT_EQ(h.core().status().controller_id, 0u) << "nor does an e-stop";
  // The first to reset a free machine controls it.
  EXPECT_TRUE(command_from(h, kStationCommands, CommandType::reset).accepted);
  EXPECT_EQ(h.core().status().controller_id, controller_id(kStation));
  EXPECT_FALSE(command_from(h, kStranger, CommandType::enable).accepted);
}

TEST(Ownership, ReleasingControlHoldsAndFreesTheMachine) {
  Harness h(sherline());
  stream_with(h, 7, 30, [](int, const MachinePoint&) {});
  EXPECT_FALSE(command_from(h, kStranger, CommandType::release_control).accepted) << "only the controller releases";
  EXPECT_TRUE(command_from(h, kStationCommands, CommandType::release_control).accepted);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_EQ(h.core().status().controller_id, 0u);
  EXPECT_TRUE(command_from(h, kStranger, CommandType::take_control).accepted) << "a free machine is anyone's";
  EXPECT_EQ(h.core().status().controller_id, controller_id(kStranger));
}

}  // namespace
}  // namespace telemill::machine_site::test
