// The impairment model's statistics: delay, each jitter distribution, order,
// loss (random, fixed bursts, Gilbert-Elliott), reordering, stalls and
// determinism by seed.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "telemill/link/impairment.hpp"

using namespace telemill;
using namespace telemill::link;
using namespace std::chrono_literals;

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
