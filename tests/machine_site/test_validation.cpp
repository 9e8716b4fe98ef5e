// Every rejection reason of the machine's own setpoint validation: each is
// counted under its reason, nothing moves, and in RUNNING the machine holds
// instead of skipping the bad setpoint.

#include <limits>

#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

constexpr std::uint64_t kSession = 7;
const MachinePoint kHome(10.0, 10.0, 10.0);

class Validation : public ::testing::Test {
 protected:
  void SetUp() override { make(); }
  void make(CoreConfig cfg = {}) {
    h = std::make_unique<Harness>(sherline(), cfg);
    h->enable_and_home(kHome);
    t0_ = h->now();
  }
  std::int64_t period_ns() const { return seconds_to_nanos(1.0 / 30.0).count(); }
  Setpoint sp(std::uint64_t seq, MachinePoint p = kHome, std::uint64_t session = kSession) const {
    Setpoint s;
    s.machine_id = 1;
    s.session_id = session;
    s.sequence = seq;
    s.period_ns = period_ns();
    s.source_time_ns = 5'000'000'000 + static_cast<std::int64_t>(seq - 1) * period_ns();
    s.p_M = p;
    return s;
  }
  // Receipt time as if the link had a constant delay from the first one.
  MonoTime rx_of(const Setpoint& s) const { return MonoTime{t0_.ns + (s.source_time_ns - 5'000'000'000)}; }
  void send(const Setpoint& s) { send_at(s, rx_of(s)); }
  void send_at(const Setpoint& s, MonoTime rx) {
    while (h->now() < rx) h->tick();  // a setpoint cannot be received before its receipt time
    h->inbox().on_setpoint(s, rx);
    h->tick();
  }
  void start_stream() {
    t0_ = h->now();
    send(sp(1));
    ASSERT_EQ(h->core().state(), MachineState::running);
  }
  void expect_rejected_into_hold(Reason r) {
    EXPECT_EQ(h->rejected(r), 1u) << to_string(r);
    EXPECT_EQ(h->counters().rejected_total, 1u);
    EXPECT_EQ(h->core().state(), MachineState::hold);
    EXPECT_EQ(h->core().status().reason, r);
    // No skip: the stream is over, its next setpoint is refused too.
    const std::uint64_t before = h->counters().rejected_total;
    send(sp(50));
    EXPECT_EQ(h->counters().rejected_total, before + 1);
    EXPECT_EQ(h->core().state(), MachineState::hold);
  }

  std::unique_ptr<Harness> h;
  MonoTime t0_{};
};

TEST_F(Validation, WrongMachineIsRejectedAndNothingStarts) {
  Setpoint s = sp(1);
  s.machine_id = 99;
  send(s);
  EXPECT_EQ(h->rejected(Reason::wrong_machine), 1u);
  EXPECT_EQ(h->core().state(), MachineState::ready);
}

TEST_F(Validation, NonFiniteCoordinateOrSpindleIsRejected) {
  Setpoint s = sp(1);
  s.p_M = MachinePoint(std::numeric_limits<double>::quiet_NaN(), 10.0, 10.0);
  send(s);
  s = sp(1);
  s.p_M = MachinePoint(10.0, std::numeric_limits<double>::infinity(), 10.0);
  send(s);
  s = sp(1);
  s.spindle_rpm = std::numeric_limits<double>::infinity();
  send(s);
  EXPECT_EQ(h->rejected(Reason::non_finite), 3u);
  EXPECT_EQ(h->core().state(), MachineState::ready);
}

TEST_F(Validation, NonFiniteMidStreamHolds) {
  start_stream();
  Setpoint s = sp(2);
  s.p_M = MachinePoint(10.0, 10.0, std::numeric_limits<double>::quiet_NaN());
  send(s);
  expect_rejected_into_hold(Reason::non_finite);
}

TEST_F(Validation, OutsideEnvelopeIsRejected) {
  send(sp(1, MachinePoint(50.001, 10.0, 10.0)));
  send(sp(1, MachinePoint(10.0, -0.001, 10.0)));
  EXPECT_EQ(h->rejected(Reason::outside_envelope), 2u);
  EXPECT_EQ(h->core().state(), MachineState::ready);
}

TEST_F(Validation, OverSpeedHolds) {
  start_stream();
  // v_max T = 1.4 / 30 = 0.0467 mm
  send(sp(2, MachinePoint(10.05, 10.0, 10.0)));
  expect_rejected_into_hold(Reason::over_speed);
}

TEST_F(Validation, OverAccelHolds) {
  start_stream();
  // a_max T^2 = 14 / 900 = 0.0156 mm: a step of 0.02 from rest is within
  // v_max T but needs more acceleration.
  send(sp(2, MachinePoint(10.02, 10.0, 10.0)));
  expect_rejected_into_hold(Reason::over_accel);
}

TEST_F(Validation, StepsAtTheLimitsAreAccepted) {
  start_stream();
  const double at = 14.0 / 900.0;  // a_max T^2, exactly
  send(sp(2, MachinePoint(10.0 + at, 10.0, 10.0)));
  send(sp(3, MachinePoint(10.0 + 3 * at, 10.0, 10.0)));
  EXPECT_EQ(h->counters().rejected_total, 0u);
  EXPECT_EQ(h->core().state(), MachineState::running);
}

TEST_F(Validation, RepeatedSequenceHolds) {
  start_stream();
  send(sp(2));
  send(sp(2));
  expect_rejected_into_hold(Reason::sequence_not_increasing);
}

TEST_F(Validation, BackwardsSequenceHolds) {
  start_stream();
  send(sp(2));
  send(sp(3));
  Setpoint back = sp(2);
  send_at(back, rx_of(sp(4)));
  expect_rejected_into_hold(Reason::sequence_not_increasing);
}

TEST_F(Validation, SequenceGapHolds) {
  start_stream();
  send(sp(3));
  expect_rejected_into_hold(Reason::sequence_gap);
}

TEST_F(Validation, OtherSessionWhileRunningHolds) {
  start_stream();
  send(sp(2, kHome, kSession + 1));
  expect_rejected_into_hold(Reason::wrong_session);
}

TEST_F(Validation, StaleSetpointHolds) {
  CoreConfig cfg;
  cfg.playout_latency_s = 0.3;
  cfg.stale_after_s = 0.05;
  make(cfg);
  start_stream();
  const Setpoint s = sp(2);
  send_at(s, rx_of(s) + seconds_to_nanos(0.08));
  expect_rejected_into_hold(Reason::stale);
}

TEST_F(Validation, BadPeriodIsRejected) {
  Setpoint s = sp(1);
  s.period_ns = 0;
  send(s);
  s.period_ns = -5;
  send(s);
  s.period_ns = 2'000'000'000;  // above max_period_s
  send(s);
  EXPECT_EQ(h->rejected(Reason::bad_period), 3u);
  EXPECT_EQ(h->core().state(), MachineState::ready);
}

TEST_F(Validation, SourceTimeOffTheCadenceHolds) {
  start_stream();
  Setpoint s = sp(2);
  s.source_time_ns -= period_ns() / 2;  // half a period early: would play twice as fast
  send(s);
  expect_rejected_into_hold(Reason::bad_period);
}

TEST_F(Validation, PeriodChangeMidStreamHolds) {
  start_stream();
  Setpoint s = sp(2);
  s.period_ns += 1000;
  send(s);
  expect_rejected_into_hold(Reason::bad_period);
}

TEST_F(Validation, NotAcceptingMotionBeforeHomingOrWhenDisabled) {
  Harness fresh(sherline());
  fresh.inbox().on_setpoint(sp(1), fresh.now());
  fresh.tick();
  EXPECT_EQ(fresh.rejected(Reason::not_accepting_motion), 1u);
  EXPECT_EQ(fresh.core().state(), MachineState::disabled);
  ASSERT_TRUE(fresh.command(CommandType::enable).accepted);
  fresh.inbox().on_setpoint(sp(1), fresh.now());
  fresh.tick();
  EXPECT_EQ(fresh.rejected(Reason::not_accepting_motion), 2u);
  EXPECT_EQ(fresh.core().state(), MachineState::needs_home);
  EXPECT_EQ(fresh.counters().steps_commanded, 0u);
}

TEST_F(Validation, JumpAtStreamStartIsRejectedAndTheSessionNeverRuns) {
  send(sp(1, MachinePoint(10.01, 10.0, 10.0)));  // 6 steps away
  EXPECT_EQ(h->rejected(Reason::jump_at_stream_start), 1u);
  EXPECT_EQ(h->core().state(), MachineState::ready);
  // The same session may not start later, even at the right place.
  send(sp(2));
  EXPECT_EQ(h->rejected(Reason::wrong_session), 1u);
  EXPECT_EQ(h->core().state(), MachineState::ready);
  // A new session at the machine's position starts.
  send(sp(1, kHome, kSession + 1));
  EXPECT_EQ(h->core().state(), MachineState::running);
}

TEST_F(Validation, WithinOneStepOfTheMachineStarts) {
  send(sp(1, MachinePoint(10.0 + 0.9 / sherline().axis[0].steps_per_mm, 10.0, 10.0)));
  EXPECT_EQ(h->core().state(), MachineState::running);
}

TEST_F(Validation, PlayoutOverflowHolds) {
  CoreConfig cfg;
  cfg.playout_latency_s = 30.0;
  make(cfg);
  t0_ = h->now();
  // 1 ms period, all setpoints at the home position, delivered as planned;
  // with 30 s of latency the buffer (4096) fills after about 4 s.
  Setpoint s = sp(1);
  s.period_ns = 1'000'000;
  s.source_time_ns = 5'000'000'000;
  h->inbox().on_setpoint(s, t0_);
  h->tick();
  ASSERT_EQ(h->core().state(), MachineState::running);
  for (std::uint64_t k = 2; k <= PlayoutBuffer::kCapacity + 2; ++k) {
    s.sequence = k;
    s.source_time_ns = 5'000'000'000 + static_cast<std::int64_t>(k - 1) * 1'000'000;
    h->inbox().on_setpoint(s, MonoTime{t0_.ns + static_cast<std::int64_t>(k - 1) * 1'000'000});
    h->tick();
  }
  EXPECT_EQ(h->rejected(Reason::playout_overflow), 1u);
  EXPECT_EQ(h->core().state(), MachineState::hold);
  EXPECT_EQ(h->core().status().reason, Reason::playout_overflow);
}

TEST_F(Validation, InboxOverflowIsCounted) {
  const Setpoint s = sp(1, MachinePoint(60.0, 0.0, 0.0));
  for (std::size_t i = 0; i < MachineCore::kSetpointInbox + 10; ++i) h->inbox().on_setpoint(s, h->now());
  h->tick();
  EXPECT_EQ(h->counters().inbox_overflow, 10u);
  EXPECT_EQ(h->rejected(Reason::outside_envelope), MachineCore::kSetpointInbox);
}

}  // namespace
}  // namespace telemill::machine_site::test
