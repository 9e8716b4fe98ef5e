// Pure parts of the link: option parsing, redundancy bookkeeping and the
// link-quality thresholds. The impairment model's statistics are in
// test_link_impairment_model.cpp, wire conversion and the guarded decoders in
// test_link_convert.cpp (all one executable).

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "telemill/link/impairment.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/link_quality.hpp"
#include "telemill/link/link_stats.hpp"
#include "telemill/link/parse.hpp"
#include "telemill/link/redundancy.hpp"

using namespace telemill;
using namespace telemill::link;
using namespace std::chrono_literals;

// ---------------------------------------------------------------- parsing

TEST(LinkParse, DurationsWithUnits) {
  EXPECT_EQ(parse_duration("250ms", "delay"), 250ms);
  EXPECT_EQ(parse_duration("1.3s", "delay"), 1300ms);
  EXPECT_EQ(parse_duration("20min", "delay"), std::chrono::minutes(20));
  EXPECT_EQ(parse_duration("80us", "delay"), 80us);
  EXPECT_EQ(parse_duration(" 5 ns ", "delay"), 5ns);
  EXPECT_EQ(parse_duration("0", "delay"), 0ns);
  EXPECT_EQ(parse_duration("1h", "delay"), std::chrono::hours(1));
}

TEST(LinkParse, DurationErrorsNameTheOption) {
  for (const char* bad : {"250", "abc", "-5ms", "3 parsecs", "", "nan s"}) {
    try {
      (void)parse_duration(bad, "jitter");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("jitter"), std::string::npos) << e.what();
    }
  }
}

TEST(LinkParse, Probabilities) {
  EXPECT_DOUBLE_EQ(parse_probability("0.03", "loss"), 0.03);
  EXPECT_DOUBLE_EQ(parse_probability("3%", "loss"), 0.03);
  EXPECT_DOUBLE_EQ(parse_probability("0", "loss"), 0.0);
  EXPECT_THROW((void)parse_probability("150%", "loss"), std::invalid_argument);
  EXPECT_THROW((void)parse_probability("-0.1", "loss"), std::invalid_argument);
  EXPECT_THROW((void)parse_probability("3 percent", "loss"), std::invalid_argument);
}

TEST(LinkParse, ImpairmentSpec) {
  const ImpairmentConfig c =
      parse_impairment_spec("delay=250ms,jitter=125ms,dist=pareto,loss=5%,burst=5,order=free,seed=9");
  EXPECT_EQ(c.delay, 250ms);
  EXPECT_EQ(c.jitter, 125ms);
  EXPECT_EQ(c.jitter_dist, JitterDistribution::pareto);
  EXPECT_DOUBLE_EQ(c.loss, 0.05);
  EXPECT_DOUBLE_EQ(c.burst_len, 5.0);
  EXPECT_EQ(c.order, JitterOrder::free);
  EXPECT_EQ(c.seed, 9u);
  EXPECT_TRUE(c.active());
  EXPECT_FALSE(parse_impairment_spec("").active());
  EXPECT_THROW((void)parse_impairment_spec("delay=250"), std::invalid_argument);
  EXPECT_THROW((void)parse_impairment_spec("latency=1s"), std::invalid_argument);
  EXPECT_THROW((void)parse_impairment_spec("loss=1.0"), std::invalid_argument);  // a link that loses all is a stall
  EXPECT_THROW((void)parse_impairment_spec("dist=cauchy"), std::invalid_argument);
  EXPECT_THROW((void)parse_transport("tcp"), std::invalid_argument);
  LinkOptions o;
  o.setpoint_history = 17;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}
// ------------------------------------------------------------ redundancy

TEST(LinkRedundancy, HistoryKeepsLastNAndResetsOnSession) {
  SetpointHistory h(4);
  Setpoint sp;
  sp.session_id = 1;
  for (std::uint64_t s = 0; s < 10; ++s) {
    sp.sequence = s;
    EXPECT_FALSE(h.push(sp, static_cast<std::int64_t>(s)));
  }
  ASSERT_EQ(h.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(h.at(i).sequence, 6 + i);
  sp.session_id = 2;
  sp.sequence = 0;
  EXPECT_TRUE(h.push(sp, 0));  // the old session must be retired
  EXPECT_EQ(h.size(), 1u);
  EXPECT_EQ(h.session(), 2u);
}

constexpr Origin kW{};  // the one writer of the single-writer cases

TEST(LinkRedundancy, FilterDeliversEachSequenceOnceAndCountsGaps) {
  SequenceFilter f;
  std::uint64_t missing = 0;
  EXPECT_EQ(f.accept(kW, 1, 5, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(f.accept(kW, 1, 5, missing), SequenceFilter::Verdict::duplicate);
  EXPECT_EQ(f.accept(kW, 1, 4, missing), SequenceFilter::Verdict::duplicate);
  EXPECT_EQ(f.accept(kW, 1, 9, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(missing, 3u);
  EXPECT_EQ(f.accept(kW, 2, 0, missing), SequenceFilter::Verdict::deliver);    // new session
  EXPECT_EQ(f.accept(kW, 1, 9, missing), SequenceFilter::Verdict::duplicate);  // late sample of the old one
}

// A stranger writing the live session id far ahead has a filter slot of its
// own: the live writer's next points are still delivered, with no gap.
TEST(LinkRedundancy, AForeignWriterCannotPoisonTheLiveStreamsFilter) {
  SequenceFilter f;
  Origin live;
  live.guid[0] = 1;
  Origin stranger;
  stranger.guid[0] = 2;
  std::uint64_t missing = 0;
  for (std::uint64_t s = 1; s <= 5; ++s) ASSERT_EQ(f.accept(live, 7, s, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(f.accept(stranger, 7, 1005, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(f.accept(live, 7, 6, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(f.accept(live, 7, 6, missing), SequenceFilter::Verdict::duplicate);
}

// A sequence number implausibly far ahead of its own stream (a flipped high
// bit) is refused whole: it neither advances the filter nor counts as missing,
// and the stream goes on as if it had never come.
TEST(LinkRedundancy, AJumpNoHistoryCouldCoverIsRefusedWithoutMovingTheFilter) {
  SequenceFilter f;
  std::uint64_t missing = 0;
  for (std::uint64_t s = 1; s <= 5; ++s) ASSERT_EQ(f.accept(kW, 7, s, missing), SequenceFilter::Verdict::deliver);
  const std::uint64_t flipped = 6 | (std::uint64_t{1} << 63);
  EXPECT_FALSE(f.plausible(kW, 7, flipped, flipped));
  EXPECT_FALSE(
      f.plausible(kW, 7, 5 + SequenceFilter::kMaxPlausibleJump + 1, 5 + SequenceFilter::kMaxPlausibleJump + 1));
  EXPECT_TRUE(f.plausible(kW, 7, 5 + SequenceFilter::kMaxPlausibleJump, 5 + SequenceFilter::kMaxPlausibleJump));
  EXPECT_TRUE(f.plausible(kW, 7, 1000, 1000));  // a long but coverable gap is a gap
  EXPECT_TRUE(f.plausible(kW, 7, 2, 4));        // old points: duplicates, not refused
  // A sample spanning more than any history, even in a session not seen yet.
  EXPECT_FALSE(f.plausible(kW, 8, 1, flipped));
  EXPECT_TRUE(f.plausible(kW, 8, flipped - 15, flipped));  // a new session may start anywhere
  // plausible() changed nothing: the next point follows on without a gap.
  EXPECT_EQ(f.accept(kW, 7, 6, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(missing, 0u);
  // A caller that skips the check still cannot make the count run away.
  EXPECT_EQ(f.accept(kW, 7, flipped, missing), SequenceFilter::Verdict::deliver);
  EXPECT_EQ(missing, SequenceFilter::kMaxPlausibleJump);
}

TEST(LinkRedundancy, OnlyASessionsSecondSampleOnIsKnown) {
  SequenceFilter f;
  Origin other;
  other.guid[3] = 1;
  std::uint64_t missing = 0;
  EXPECT_FALSE(f.known(kW, 7));
  f.accept(kW, 7, 1, missing);
  EXPECT_TRUE(f.known(kW, 7));
  EXPECT_FALSE(f.known(other, 7));
  EXPECT_FALSE(f.known(kW, 8));
}

TEST(LinkCounters, AddsSaturateInsteadOfWrapping) {
  LinkCounters c;
  LinkCounters::inc(c.setpoints_missing, UINT64_MAX - 2);
  LinkCounters::inc(c.setpoints_missing, 5);
  EXPECT_EQ(c.snapshot(0).setpoints_missing, UINT64_MAX);
  LinkCounters::inc(c.setpoints_missing);
  EXPECT_EQ(c.snapshot(0).setpoints_missing, UINT64_MAX);
  LinkCounters::inc(c.samples_far_ahead);
  LinkCounters::inc(c.samples_far_ahead, 2);
  EXPECT_EQ(c.snapshot(0).samples_far_ahead, 3u);
}

// Redundancy against the loss model itself: N-1 consecutive losses lose nothing.
TEST(LinkRedundancy, NMinusOneConsecutiveLossesLoseNothing) {
  for (std::size_t n : {3u, 4u, 8u, 16u}) {
    ImpairmentConfig c;
    c.loss = 0.1;
    c.burst_len = static_cast<double>(n - 1);
    c.seed = 29;
    ImpairmentModel m(c, MonoTime{0});
    SetpointHistory h(n);
    SequenceFilter f;
    std::uint64_t delivered = 0, missing_total = 0;
    std::uint64_t expect = 0;
    Setpoint sp;
    sp.session_id = 1;
    const std::uint64_t total = 20000;
    for (std::uint64_t s = 0; s < total; ++s) {
      sp.sequence = s;
      h.push(sp, 0);
      if (m.next(MonoTime{static_cast<std::int64_t>(s)}).drop) continue;
      for (std::size_t i = 0; i < h.size(); ++i) {
        std::uint64_t missing = 0;
        if (f.accept(kW, 1, h.at(i).sequence, missing) == SequenceFilter::Verdict::deliver) {
          EXPECT_EQ(h.at(i).sequence, expect);
          expect = h.at(i).sequence + 1;
          ++delivered;
          missing_total += missing;
        }
      }
    }
    SCOPED_TRACE(n);
    EXPECT_EQ(missing_total, 0u);
    // Only a burst at the very end may remain undelivered.
    EXPECT_GE(delivered, total - (n - 1));
  }
}
// ---- link quality: the staleness threshold and the delay spread ----

namespace {
constexpr std::int64_t kMs = 1'000'000;
}  // namespace

TEST(LinkQuality, ACleanLinkKeepsTheConfiguredLease) {
  LinkQualityEstimator e(1000 * kMs, 10'000 * kMs);
  for (std::int64_t k = 0; k < 200; ++k) e.note(k * 50 * kMs + 7, k * 50 * kMs - 123'456'789);  // offset cancels
  const LinkQuality q = e.quality();
  EXPECT_EQ(q.max_gap_ns, 50 * kMs);
  EXPECT_EQ(q.delay_spread_ns, 0);
  EXPECT_EQ(q.stale_after_ns, 1000 * kMs);
  EXPECT_FALSE(e.stale(199 * 50 * kMs + 1000 * kMs));
  EXPECT_TRUE(e.stale(199 * 50 * kMs + 1001 * kMs));
}

TEST(LinkQuality, AJitteryLinkRaisesTheThresholdToThreeTimesItsLongestGapWithinTheHardBound) {
  LinkQualityEstimator e(1000 * kMs, 10'000 * kMs);
  std::int64_t rx = 0;
  for (int k = 0; k < 100; ++k) {
    rx += k == 50 ? 900 * kMs : 50 * kMs;  // one heartbeat held up 0.9 s (within the lease: not a loss)
    e.note(rx, k * 50 * kMs);
  }
  EXPECT_EQ(e.quality().max_gap_ns, 900 * kMs);
  EXPECT_EQ(e.stale_after_ns(), 2700 * kMs);
  EXPECT_GT(e.quality().delay_spread_ns, 800 * kMs);
  rx += 2600 * kMs;  // a gap within the raised threshold grows it further
  e.note(rx, 0);
  EXPECT_EQ(e.stale_after_ns(), 7800 * kMs);
  rx += 7000 * kMs;  // and again, up to the hard bound
  e.note(rx, 0);
  EXPECT_EQ(e.stale_after_ns(), 10'000 * kMs);
  LinkQualityEstimator f(1000 * kMs, 10'000 * kMs);
  f.note(0, 0);
  f.note(1500 * kMs, 0);  // longer than the threshold in force: a loss, not jitter
  EXPECT_EQ(f.stale_after_ns(), 1000 * kMs);
}

TEST(LinkQuality, ThresholdNeverExceedsTheDdsLease) {
  LinkQualityEstimator e(1000 * kMs, 4000 * kMs);
  e.note(0, 0);
  e.note(900 * kMs, 0);
  e.note(3600 * kMs, 0);
  EXPECT_EQ(e.stale_after_ns(), 4000 * kMs);
}

TEST(LinkQuality, ARestartedPeerStartsANewWindow) {
  LinkQualityEstimator e(1000 * kMs, 10'000 * kMs);
  e.note(0, 0);
  e.note(900 * kMs, 0);
  EXPECT_EQ(e.stale_after_ns(), 2700 * kMs);
  e.restart();
  EXPECT_EQ(e.stale_after_ns(), 1000 * kMs);
  EXPECT_FALSE(e.stale(INT64_MAX / 2)) << "nothing heard yet: nothing to be stale";
}
