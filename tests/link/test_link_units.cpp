// Pure parts of the link: option parsing, the impairment model's statistics,
// redundancy bookkeeping, wire conversion and the guarded decoders.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <stdexcept>
#include <vector>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"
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

// ------------------------------------------------------ impairment model

namespace {
struct FateRun {
  std::vector<PacketFate> fates;
  std::size_t lost() const {
    return static_cast<std::size_t>(std::count_if(fates.begin(), fates.end(), [](auto& f) { return f.drop; }));
  }
};
// Packets arriving every `gap` from t = 0.
FateRun simulate(const ImpairmentConfig& c, std::size_t n, Nanos gap = 1ms) {
  ImpairmentModel m(c, MonoTime{0});
  FateRun r;
  r.fates.reserve(n);
  for (std::size_t i = 0; i < n; ++i) r.fates.push_back(m.next(MonoTime{0} + gap * static_cast<std::int64_t>(i)));
  return r;
}
double delay_ms(const FateRun& r, std::size_t i, Nanos gap = 1ms) {
  return static_cast<double>((r.fates[i].due - (MonoTime{0} + gap * static_cast<std::int64_t>(i))).count()) * 1e-6;
}
double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}
}  // namespace

TEST(LinkImpairmentModel, ConstantDelayIsExact) {
  ImpairmentConfig c;
  c.delay = 250ms;
  const FateRun r = simulate(c, 1000);
  for (std::size_t i = 0; i < r.fates.size(); ++i) {
    ASSERT_FALSE(r.fates[i].drop);
    ASSERT_DOUBLE_EQ(delay_ms(r, i), 250.0);
  }
}

TEST(LinkImpairmentModel, JitterDistributionsHaveTheirMoments) {
  for (auto dist : {JitterDistribution::normal, JitterDistribution::uniform, JitterDistribution::exponential,
                    JitterDistribution::pareto}) {
    ImpairmentConfig c;
    c.delay = 100ms;
    c.jitter = 20ms;
    c.jitter_dist = dist;
    c.order = JitterOrder::free;
    c.seed = 3;
    const std::size_t n = 200000;
    const FateRun r = simulate(c, n);
    std::vector<double> d(n);
    double sum = 0, sum2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      d[i] = delay_ms(r, i);
      sum += d[i];
      sum2 += d[i] * d[i];
    }
    const double mean = sum / static_cast<double>(n);
    const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
    SCOPED_TRACE(static_cast<int>(dist));
    const double lo = *std::min_element(d.begin(), d.end());
    const double hi = *std::max_element(d.begin(), d.end());
    EXPECT_LE(hi, 100.0 + 200.0 + 1e-6);  // capped at 10 x jitter
    switch (dist) {
      case JitterDistribution::normal:
        EXPECT_NEAR(mean, 100.0, 0.2);
        EXPECT_NEAR(sd, 20.0, 0.3);
        break;
      case JitterDistribution::uniform:
        EXPECT_NEAR(mean, 100.0, 0.2);
        EXPECT_NEAR(sd, 20.0 / std::sqrt(3.0), 0.2);
        EXPECT_GE(lo, 80.0);
        EXPECT_LE(hi, 120.0);
        break;
      case JitterDistribution::exponential:
        EXPECT_NEAR(mean, 120.0, 0.3);
        EXPECT_GE(lo, 100.0);
        EXPECT_NEAR(percentile(d, 0.5), 100.0 + 20.0 * std::log(2.0), 0.3);
        break;
      case JitterDistribution::pareto:
        // Heavy tail, capped at 10 x jitter: E[min(X, M)] - x_m for Pareto(x_m, 1.5)
        // with x_m = 10 ms and M = 210 ms is 30 - 2 x_m^1.5 M^-0.5 - 10 = 15.64 ms.
        EXPECT_GE(lo, 100.0);
        EXPECT_NEAR(mean, 100.0 + 30.0 - 2.0 * std::pow(10.0, 1.5) / std::sqrt(210.0) - 10.0, 0.5);
        EXPECT_GT(percentile(d, 0.999), 100.0 + 5 * 20.0);
        break;
    }
  }
}

TEST(LinkImpairmentModel, FifoNeverReordersFreeDoes) {
  ImpairmentConfig c;
  c.delay = 50ms;
  c.jitter = 20ms;
  c.seed = 5;
  const FateRun fifo = simulate(c, 20000);
  for (std::size_t i = 1; i < fifo.fates.size(); ++i) ASSERT_GE(fifo.fates[i].due, fifo.fates[i - 1].due);
  c.order = JitterOrder::free;
  const FateRun fr = simulate(c, 20000);
  std::size_t inversions = 0;
  for (std::size_t i = 1; i < fr.fates.size(); ++i) inversions += fr.fates[i].due < fr.fates[i - 1].due ? 1u : 0u;
  EXPECT_GT(inversions, 1000u);
}

TEST(LinkImpairmentModel, RandomLossRate) {
  ImpairmentConfig c;
  c.loss = 0.03;
  c.seed = 11;
  const std::size_t n = 200000;
  const FateRun r = simulate(c, n);
  // binomial sd = sqrt(n p (1-p)) = 76; allow 5 sd
  EXPECT_NEAR(static_cast<double>(r.lost()), 0.03 * n, 5 * 76.3);
}

namespace {
std::map<std::size_t, std::size_t> burst_histogram(const FateRun& r) {
  std::map<std::size_t, std::size_t> h;
  std::size_t run = 0;
  for (const auto& f : r.fates) {
    if (f.drop) {
      ++run;
    } else if (run > 0) {
      ++h[run];
      run = 0;
    }
  }
  return h;
}
}  // namespace

TEST(LinkImpairmentModel, FixedBurstsOfK) {
  ImpairmentConfig c;
  c.loss = 0.05;
  c.burst_len = 5;
  c.burst_model = BurstModel::fixed;
  c.seed = 13;
  const std::size_t n = 400000;
  const FateRun r = simulate(c, n);
  EXPECT_NEAR(static_cast<double>(r.lost()) / static_cast<double>(n), 0.05, 0.004);
  const auto h = burst_histogram(r);
  // Every loss run is exactly 5: bursts are separated by at least one packet.
  ASSERT_EQ(h.size(), 1u);
  EXPECT_GT(h.at(5), 3000u);
}

TEST(LinkImpairmentModel, GilbertElliottMeanBurst) {
  ImpairmentConfig c;
  c.loss = 0.05;
  c.burst_len = 4;
  c.burst_model = BurstModel::gilbert;
  c.seed = 17;
  const std::size_t n = 400000;
  const FateRun r = simulate(c, n);
  EXPECT_NEAR(static_cast<double>(r.lost()) / static_cast<double>(n), 0.05, 0.005);
  const auto h = burst_histogram(r);
  double runs = 0, total = 0;
  for (auto [len, cnt] : h) {
    runs += static_cast<double>(cnt);
    total += static_cast<double>(len * cnt);
  }
  EXPECT_NEAR(total / runs, 4.0, 0.15);
  EXPECT_GT(h.size(), 8u);  // geometric: many different lengths
}

TEST(LinkImpairmentModel, ReorderHoldsBackAFraction) {
  ImpairmentConfig c;
  c.delay = 10ms;
  c.reorder = 0.02;
  c.reorder_delay = 7ms;
  c.seed = 19;
  const std::size_t n = 100000;
  const FateRun r = simulate(c, n);
  std::size_t held = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!r.fates[i].reordered) continue;
    ++held;
    EXPECT_DOUBLE_EQ(delay_ms(r, i), 17.0);
    // The next packet that was not held back overtakes this one.
    if (i + 1 < n && !r.fates[i + 1].reordered) {
      EXPECT_LT(r.fates[i + 1].due, r.fates[i].due);
    }
  }
  EXPECT_NEAR(static_cast<double>(held) / static_cast<double>(n), 0.02, 0.003);
}

TEST(LinkImpairmentModel, StallDropsEverythingInItsWindow) {
  ImpairmentConfig c;
  c.stall_after = 100ms;
  c.stall_for = 50ms;
  const FateRun r = simulate(c, 300);
  for (std::size_t i = 0; i < 300; ++i) {
    const bool in = i >= 100 && i < 150;
    EXPECT_EQ(r.fates[i].drop, in) << i;
    if (in) {
      EXPECT_EQ(r.fates[i].why, PacketFate::Why::stall);
    }
  }
}

TEST(LinkImpairmentModel, DeterministicWithASeed) {
  ImpairmentConfig c = parse_impairment_spec("delay=30ms,jitter=10ms,loss=4%,burst=3,reorder=1%,order=free,seed=23");
  const FateRun a = simulate(c, 50000), b = simulate(c, 50000);
  for (std::size_t i = 0; i < a.fates.size(); ++i) {
    ASSERT_EQ(a.fates[i].drop, b.fates[i].drop);
    ASSERT_EQ(a.fates[i].due, b.fates[i].due);
  }
  c.seed = 24;
  const FateRun d = simulate(c, 50000);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.fates.size(); ++i) differ += a.fates[i].due != d.fates[i].due ? 1u : 0u;
  EXPECT_GT(differ, 40000u);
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
