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
  EXPECT_DOUBLE_EQ(c.choose(kT, 1e6), PlayoutLatencyChooser::kMaxLinkLatencyS);
  EXPECT_DOUBLE_EQ(c.choose(kT, std::nan("")), 0.3);
  c.observe_stream(0.4);
  EXPECT_NEAR(c.choose(kT), 2 * kT + 0.8, 1e-12);
  EXPECT_NEAR(c.choose(kT, 0.1), 2 * kT + 0.8, 1e-12);
}

// The core takes the link's measure at the next stream's start, never during one.
TEST(PlayoutChoice, TheCoreChoosesFromTheLinkAtStreamStart) {
  CoreConfig cfg;
  cfg.playout_latency_s = -1.0;
  Harness h(sherline(), cfg);
  const MachinePoint home(10.0, 10.0, 10.0);
  h.enable_and_home(home);
  LinkQuality q;
  q.heartbeats = 100;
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
