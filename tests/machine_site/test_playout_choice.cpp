// The playout latency of a stream, chosen when it opens: fixed, or from
// earlier streams and the link's measured delay spread (auto), never below
// what either rule asks for.

#include <gtest/gtest.h>

#include "support.hpp"
#include "telemill/machine_site/playout.hpp"

namespace telemill::machine_site::test {
namespace {

constexpr double kT = 1.0 / 30.0;

TEST(PlayoutChoice, FixedIgnoresTheLink) {
  PlayoutLatencyChooser c(0.3);
  EXPECT_DOUBLE_EQ(c.choose(kT, 4.0), 0.3);
}

TEST(PlayoutChoice, AutoCoversTheLinksSpreadAndEarlierStreams) {
  PlayoutLatencyChooser c(-1.0);
  EXPECT_DOUBLE_EQ(c.choose(kT), 0.3);
  EXPECT_DOUBLE_EQ(c.choose(kT, 0.001), 0.3) << "a quiet link never lowers the first stream's latency";
  EXPECT_NEAR(c.choose(kT, 3.5), 2 * kT + 1.5 * 3.5 + 0.05, 1e-12);
  EXPECT_NEAR(c.choose(kT, 3.5, PlayoutLatencyChooser::kSettledHeartbeats - 1), 2 * kT + 2.5 * 3.5 + 0.05, 1e-12)
      << "a spread from the link's first seconds is widened";
  EXPECT_DOUBLE_EQ(c.choose(kT, 1e6), PlayoutLatencyChooser::kMaxLinkLatencyS);
  EXPECT_DOUBLE_EQ(c.choose(kT, std::nan("")), 0.3);
  c.observe_stream(0.4);
  EXPECT_NEAR(c.choose(kT), 2 * kT + 0.8, 1e-12);
  EXPECT_NEAR(c.choose(kT, 0.1), 2 * kT + 0.8, 1e-12);
  c.observe_late(0.3);
  EXPECT_NEAR(c.choose(kT), 2 * kT + 0.8, 1e-12) << "a late arrival below the worst accepted one changes nothing";
  c.observe_late(0.6);
  EXPECT_NEAR(c.choose(kT), 2 * kT + 1.2, 1e-12);
  c.observe_stream(0.1);
  EXPECT_NEAR(c.choose(kT), 2 * kT + 0.2, 1e-12) << "the last stream's lateness replaces an older one";
}

// A stream that starves never accepts the setpoint it waited for; that one,
// arriving after the hold, sets the next stream's latency.
TEST(PlayoutChoice, ASetpointArrivingAfterItsStreamStarvedSetsTheNextLatency) {
  CoreConfig cfg;
  cfg.playout_latency_s = -1.0;
  Harness h(sherline(), cfg);
  const MachinePoint home(10.0, 10.0, 10.0);
  h.enable_and_home(home);
  const std::int64_t per = seconds_to_nanos(kT).count();
  const MonoTime t0 = h.now();
  h.inbox().on_setpoint(stream_setpoint(0, per, home), t0);
  h.tick();
  ASSERT_EQ(h.core().state(), MachineState::running);
  ASSERT_DOUBLE_EQ(h.core().status().playout_latency_s, 0.3);
  // Nothing more comes until the stream starves.
  for (int i = 0; i < 2000 && h.core().state() == MachineState::running; ++i) h.tick();
  ASSERT_EQ(h.core().state(), MachineState::hold);
  ASSERT_EQ(h.core().status().reason, Reason::stream_starved);
  // The missing setpoint arrives, 0.5 s behind its schedule.
  ASSERT_LT(h.now().ns, t0.ns + per + 500'000'000);
  h.run_for(static_cast<double>(t0.ns + per + 500'000'000 - h.now().ns) * 1e-9);
  h.inbox().on_setpoint(stream_setpoint(1, per, home), MonoTime{t0.ns + per + 500'000'000});
  h.tick();
  ASSERT_EQ(h.core().streams_total(), 1u);
  EXPECT_NEAR(h.core().streams()[0].late_after_end_s, 0.5, 1e-6);
  EXPECT_EQ(h.core().streams()[0].ended_by, Reason::stream_starved);
  // The next session's latency covers it.
  h.inbox().on_setpoint(stream_setpoint(0, per, home, 9'000'000'000, 1, 2), h.now());
  h.tick();
  ASSERT_EQ(h.core().state(), MachineState::running);
  EXPECT_NEAR(h.core().status().playout_latency_s, 2 * kT + 2 * 0.5, 1e-6);
}

// The core takes the link's measure at the next stream's start, never during one.
TEST(PlayoutChoice, TheCoreChoosesFromTheLinkAtStreamStart) {
  CoreConfig cfg;
  cfg.playout_latency_s = -1.0;
  Harness h(sherline(), cfg);
  const MachinePoint home(10.0, 10.0, 10.0);
  h.enable_and_home(home);
  LinkQuality q;
  q.heartbeats = PlayoutLatencyChooser::kSettledHeartbeats;
  q.delay_spread_ns = 2'000'000'000;
  h.inbox().on_link_quality(q);
  const std::int64_t per = seconds_to_nanos(kT).count();
  h.inbox().on_setpoint(stream_setpoint(0, per, home), h.now());
  h.tick();
  ASSERT_EQ(h.core().state(), MachineState::running);
  const double chosen = h.core().status().playout_latency_s;
  EXPECT_NEAR(chosen, 2 * kT + 3.0 + 0.05, 1e-6);
  q.delay_spread_ns = 5'000'000'000;
  h.inbox().on_link_quality(q);
  h.inbox().on_setpoint(stream_setpoint(1, per, home), h.now());
  h.tick();
  EXPECT_DOUBLE_EQ(h.core().status().playout_latency_s, chosen) << "constant while the stream lasts";
}

}  // namespace
}  // namespace telemill::machine_site::test
