// Session recovery in deterministic lock-step time: an outage of the
// station-to-machine direction starves the machine, which holds on the path
// the station proved free; the station learns it from status, holds its
// tool, and once the machine reports itself at rest opens a new session
// there. No step is lost, nothing moves but along a stream, and the run
// goes on.

#include <gtest/gtest.h>

#include "lockstep_system.hpp"

namespace telemill::testing {
namespace {

LockstepResult run_with_outage(Nanos delay) {
  LockstepOptions o;
  o.task = "trace-bump";
  o.delay = delay;
  o.outage_at = std::chrono::seconds(10);
  o.outage_for = std::chrono::seconds(2);
  return run_lockstep(o);
}

std::uint64_t rejected(const MachineCounters& c, Reason r) {
  return c.rejected[static_cast<std::size_t>(r)];
}

void expect_clean_recovery(const LockstepResult& r) {
  const MachineCounters& c = r.final_status.counters;
  ASSERT_GT(r.setpoints_dropped, 0u);
  EXPECT_EQ(r.station.recoveries, r.station.holds_seen) << "every stop recovered";
  EXPECT_EQ(r.final_status.session_id, r.sent.back().session_id) << "the machine runs the station's last session";
  EXPECT_EQ(c.steps_lost, 0u);
  // Nothing was refused but the points of stopped sessions still in flight.
  EXPECT_EQ(c.rejected_total, rejected(c, Reason::wrong_session) + rejected(c, Reason::not_accepting_motion) +
                                  rejected(c, Reason::jump_at_stream_start));
  // Every setpoint of the last session was executed.
  std::uint64_t last_session_sent = 0;
  for (const Setpoint& sp : r.sent) last_session_sent += sp.session_id == r.sent.back().session_id ? 1u : 0u;
  EXPECT_EQ(r.final_status.last_sequence, last_session_sent);
  EXPECT_GT(last_session_sent, 100u) << "the station should drive again well before the task's end";
}

// At 1.3 s one way the station learns of the hold after the outage has
// passed: one hold, one recovery, and the new session runs at once.
TEST(LockstepRecovery, AnOutageHoldsTheMachineAndTheStationRecoversByItself) {
  const LockstepResult r = run_with_outage(std::chrono::milliseconds(1300));
  expect_clean_recovery(r);
  EXPECT_EQ(r.final_status.counters.holds, 2u) << "the outage's hold, and the stream's own end";
  EXPECT_EQ(r.station.holds_seen, 1u);
  EXPECT_EQ(r.station.holds_machine, 1u);
  EXPECT_EQ(r.station.holds_refused, 0u);
  EXPECT_EQ(rejected(r.final_status.counters, Reason::jump_at_stream_start), 0u);
}

// At 250 ms the station re-opens while the outage still lasts, so the new
// session's first points are lost too; its later points reach a machine at
// rest elsewhere and are refused as a jump. The station sees its session
// refused (seen_session names it, nothing began) and opens another.
TEST(LockstepRecovery, ASessionWhoseOpeningIsLostIsRefusedAndReopened) {
  const LockstepResult r = run_with_outage(std::chrono::milliseconds(250));
  expect_clean_recovery(r);
  EXPECT_EQ(r.station.holds_seen, 2u);
  EXPECT_EQ(r.station.holds_machine, 2u);
  EXPECT_EQ(r.station.holds_refused, 1u);
  EXPECT_EQ(rejected(r.final_status.counters, Reason::jump_at_stream_start), 1u);
  EXPECT_EQ(r.sent.back().session_id, r.sent.front().session_id + 2);
}

}  // namespace
}  // namespace telemill::testing
