// The state machine and its commands: every command is acknowledged with
// accept/reject and a reason; e-stop stops step output at once and needs an
// explicit reset; after a fault or e-stop the machine needs homing again.

#include <limits>

#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

const MachinePoint kHome(10.0, 10.0, 10.0);

Setpoint stream_sp(std::uint64_t session, std::uint64_t seq, MachinePoint p) {
  Setpoint s;
  s.machine_id = 1;
  s.session_id = session;
  s.sequence = seq;
  s.period_ns = seconds_to_nanos(1.0 / 30.0).count();
  s.source_time_ns = static_cast<std::int64_t>(seq) * s.period_ns;
  s.p_M = p;
  return s;
}

// Starts a session at the machine's position and keeps it moving in +x at
// full speed for `seconds`, delivered on time.
void run_stream(Harness& h, std::uint64_t session, double seconds) {
  MachinePoint p = h.core().commanded_p_M();
  const std::int64_t per = seconds_to_nanos(1.0 / 30.0).count();
  const MonoTime t0 = h.now();
  const double a_step = 14.0 / 900.0;
  double v_step = 0.0;
  const auto n = static_cast<std::uint64_t>(seconds * 30.0);
  for (std::uint64_t k = 1; k <= n; ++k) {
    const Setpoint s = stream_sp(session, k, p);
    const MonoTime rx = t0 + Nanos{static_cast<std::int64_t>(k - 1) * per};
    while (h.now() < rx) h.tick();
    h.inbox().on_setpoint(s, rx);
    v_step = std::min(v_step + a_step, 1.4 / 30.0);
    p = p + MachineVec(v_step, 0.0, 0.0);
  }
}

TEST(Commands, StartsDisabledAndEnablesIntoNeedsHome) {
  Harness h(sherline());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::disabled);
  auto ack = h.command(CommandType::home, kHome);
  EXPECT_FALSE(ack.accepted);
  EXPECT_EQ(ack.reason, Reason::wrong_state);
  ack = h.command(CommandType::enable);
  EXPECT_TRUE(ack.accepted);
  EXPECT_EQ(ack.state_after, MachineState::needs_home);
  EXPECT_EQ(ack.command_id, 2u);
  EXPECT_EQ(ack.machine_id, 1u);
}

TEST(Commands, HomeChecksItsReference) {
  Harness h(sherline());
  h.command(CommandType::enable);
  auto ack = h.command(CommandType::home, MachinePoint(std::numeric_limits<double>::quiet_NaN(), 0, 0));
  EXPECT_FALSE(ack.accepted);
  EXPECT_EQ(ack.reason, Reason::bad_command);
  ack = h.command(CommandType::home, MachinePoint(80.0, 0, 0));
  EXPECT_EQ(ack.reason, Reason::bad_command);
  EXPECT_EQ(h.core().state(), MachineState::needs_home);
  ack = h.command(CommandType::home, kHome);
  EXPECT_TRUE(ack.accepted);
  EXPECT_EQ(ack.state_after, MachineState::ready);
  // The controller's and the table's idea of the position agree after homing.
  h.run_for(0.05);
  EXPECT_NEAR(h.core().status().table_p_M.x(), kHome.x(), 1e-3);
  EXPECT_NEAR(h.core().status().motor_p_M.x(), kHome.x(), 1e-3);
}

TEST(Commands, WrongMachineAndUnknownTypeAreRefused) {
  Harness h(sherline());
  auto ack = h.command(CommandType::enable, {}, false, 0.0, 42);
  EXPECT_FALSE(ack.accepted);
  EXPECT_EQ(ack.reason, Reason::wrong_machine);
  EXPECT_EQ(h.core().state(), MachineState::disabled);
  ack = h.command(static_cast<CommandType>(200));
  EXPECT_FALSE(ack.accepted);
  EXPECT_EQ(ack.reason, Reason::bad_command);
}

TEST(Commands, SpindleAndCoolant) {
  Harness h(sherline());
  EXPECT_EQ(h.command(CommandType::spindle, {}, true, 1000.0).reason, Reason::wrong_state);
  h.enable_and_home(kHome);
  EXPECT_EQ(h.command(CommandType::spindle, {}, true, 5000.0).reason, Reason::bad_command);  // above 2800
  EXPECT_EQ(h.command(CommandType::spindle, {}, true, -1.0).reason, Reason::bad_command);
  EXPECT_EQ(h.command(CommandType::spindle, {}, true, std::numeric_limits<double>::quiet_NaN()).reason,
            Reason::bad_command);
  EXPECT_TRUE(h.command(CommandType::spindle, {}, true, 2000.0).accepted);
  EXPECT_TRUE(h.command(CommandType::coolant, {}, true).accepted);
  h.run_for(0.05);
  EXPECT_TRUE(h.sink().last_status.spindle_on);
  EXPECT_DOUBLE_EQ(h.sink().last_status.spindle_rpm, 2000.0);
  EXPECT_TRUE(h.sink().last_status.coolant_on);
  EXPECT_TRUE(h.command(CommandType::spindle, {}, false, 0.0).accepted);
  EXPECT_FALSE(h.core().status().spindle_on);
}

TEST(Commands, EstopStopsStepOutputAtOnceAndNeedsReset) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  h.command(CommandType::spindle, {}, true, 1000.0);
  run_stream(h, 1, 3.0);
  h.run_for(0.1);  // moving at speed now
  ASSERT_EQ(h.core().state(), MachineState::running);
  ASSERT_GT(std::fabs(h.core().commanded_v_M().x()), 1.0);
  auto ack = h.command(CommandType::estop);
  EXPECT_TRUE(ack.accepted);
  EXPECT_EQ(ack.state_after, MachineState::estop);
  const std::uint64_t steps = h.sim().axis(0).steps_commanded();
  h.run_for(0.5);
  EXPECT_EQ(h.sim().axis(0).steps_commanded(), steps) << "no step pulse after the e-stop";
  EXPECT_EQ(h.core().state(), MachineState::estop);
  EXPECT_FALSE(h.core().status().spindle_on);
  EXPECT_EQ(h.command(CommandType::enable).reason, Reason::wrong_state);
  EXPECT_EQ(h.command(CommandType::home, kHome).reason, Reason::wrong_state);
  EXPECT_EQ(h.command(CommandType::resume).reason, Reason::wrong_state);
  ack = h.command(CommandType::reset);
  EXPECT_TRUE(ack.accepted);
  EXPECT_EQ(ack.state_after, MachineState::disabled);
  EXPECT_EQ(h.command(CommandType::enable).state_after, MachineState::needs_home) << "position unknown after e-stop";
  EXPECT_EQ(h.command(CommandType::home, kHome).state_after, MachineState::ready);
}

TEST(Commands, FeedHoldStopsAndResumeNeedsAFreshStream) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  run_stream(h, 1, 3.0);
  h.run_for(0.1);
  ASSERT_EQ(h.core().state(), MachineState::running);
  auto ack = h.command(CommandType::feed_hold);
  EXPECT_TRUE(ack.accepted);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_EQ(h.core().status().reason, Reason::feed_hold);
  EXPECT_EQ(h.command(CommandType::resume).reason, Reason::wrong_state) << "still decelerating";
  h.run_for(0.5);
  ASSERT_EQ(h.core().commanded_v_M().norm(), 0.0);
  // Latched: even a fresh stream at the position is refused until resume.
  const MachinePoint here = h.core().commanded_p_M();
  h.inbox().on_setpoint(stream_sp(2, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.rejected(Reason::not_accepting_motion), 1u);
  EXPECT_TRUE(h.command(CommandType::resume).accepted);
  EXPECT_EQ(h.core().state(), MachineState::ready);
  h.inbox().on_setpoint(stream_sp(3, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::running);
}

TEST(Commands, DisableRefusedWhileMovingAcceptedAtRest) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  run_stream(h, 1, 3.0);
  h.run_for(0.1);
  EXPECT_EQ(h.command(CommandType::disable).reason, Reason::wrong_state);
  h.command(CommandType::feed_hold);
  h.run_for(0.5);
  auto ack = h.command(CommandType::disable);
  EXPECT_TRUE(ack.accepted);
  EXPECT_EQ(ack.state_after, MachineState::disabled);
  EXPECT_EQ(h.command(CommandType::enable).state_after, MachineState::ready) << "disable keeps the home";
}

TEST(Commands, ResetInReadyIsRefused) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  EXPECT_EQ(h.command(CommandType::reset).reason, Reason::wrong_state);
}

TEST(Commands, PeerLossHoldsAndBlocksNewStreamsUntilBack) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  run_stream(h, 1, 3.0);
  h.run_for(0.1);
  h.inbox().on_peer_alive(false, h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_EQ(h.core().status().reason, Reason::link_lost);
  h.run_for(0.5);
  const MachinePoint here = h.core().commanded_p_M();
  h.inbox().on_setpoint(stream_sp(2, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.rejected(Reason::not_accepting_motion), 1u);
  h.inbox().on_peer_alive(true, h.now());
  h.inbox().on_setpoint(stream_sp(3, 1, here), h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::running);
}

// A backend whose reads fail on demand, standing in for a drive that stops answering.
class FlakyBackend final : public DriveBackend {
 public:
  bool fail{false};
  const char* name() const noexcept override { return "flaky"; }

 protected:
  Status do_read(MonoTime, DriveFeedback&) noexcept override { return fail ? Status::device_fault : Status::ok; }
  Status do_write(MonoTime, const DriveTargets&) noexcept override { return Status::ok; }
  Status do_enable(bool, MonoTime) noexcept override { return Status::ok; }
  Status do_home(const std::array<double, 3>&, MonoTime) noexcept override { return Status::ok; }
  Status do_stop_output(MonoTime) noexcept override {
    ++stops;
    return Status::ok;
  }

 public:
  int stops{0};
};

TEST(Commands, DriveFaultNeedsResetAndHomingAgain) {
  FlakyBackend drive;
  KeepingSink sink;
  MachineCore core(sherline(), CoreConfig{}, drive, sink);
  MonoTime t{0};
  auto cmd = [&](CommandType type, MachinePoint p = {}) {
    Command c;
    c.machine_id = 1;
    c.type = type;
    c.p_M = p;
    core.on_command(c, t);
    core.step(t);
    t = t + core.servo_period();
    return sink.acks.back();
  };
  cmd(CommandType::enable);
  cmd(CommandType::home, kHome);
  ASSERT_EQ(core.state(), MachineState::ready);
  drive.fail = true;
  EXPECT_EQ(core.step(t), Status::device_fault);
  EXPECT_EQ(core.state(), MachineState::fault);
  EXPECT_EQ(core.status().reason, Reason::drive_fault);
  EXPECT_EQ(drive.stops, 1);
  drive.fail = false;
  EXPECT_EQ(cmd(CommandType::enable).reason, Reason::wrong_state);
  EXPECT_EQ(cmd(CommandType::reset).state_after, MachineState::needs_home);
  EXPECT_EQ(cmd(CommandType::home, kHome).state_after, MachineState::ready);
}

// A sample from a writer that does not own the running session (its own
// session id, or the live one far ahead) is refused without holding the
// machine, and is not one of the stream's received setpoints: it shows only
// under rejected[foreign_writer].
TEST(Commands, AStrangersSetpointsAreRefusedUncountedAndDoNotHold) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  run_stream(h, 1, 1.0);
  h.tick();  // takes the last one in
  ASSERT_EQ(h.core().state(), MachineState::running);
  EXPECT_EQ(h.counters().received, 30u);
  Setpoint foreign_session = stream_sp(991, 1, h.core().commanded_p_M());
  foreign_session.origin.guid[0] = 9;
  Setpoint far_ahead = stream_sp(1, 1030, h.core().commanded_p_M());
  far_ahead.origin.guid[0] = 9;
  h.inbox().on_setpoint(foreign_session, h.now());
  h.inbox().on_setpoint(far_ahead, h.now());
  h.tick();
  EXPECT_EQ(h.counters().received, 30u);
  EXPECT_EQ(h.rejected(Reason::foreign_writer), 2u);
  EXPECT_EQ(h.counters().rejected_total, 2u);
  EXPECT_EQ(h.core().state(), MachineState::running);
  EXPECT_EQ(h.counters().holds, 0u);
  // The live stream plays out to its end: only its running dry holds.
  h.run_for(1.5);
  EXPECT_EQ(h.counters().executed, 30u);
  EXPECT_EQ(h.counters().holds, 1u);
  EXPECT_EQ(h.core().status().reason, Reason::stream_starved);
}

}  // namespace
}  // namespace telemill::machine_site::test
