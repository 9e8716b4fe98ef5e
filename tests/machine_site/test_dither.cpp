// A hand held still is not still: the device's noise and the operator's
// tremor reach the virtual tool, which follows them within the machine's
// limits. Seen on the two-process demo: the tool dithered by a few
// micrometres in X and Y on every setpoint while it descended, so the
// backlash compensation reversed at up to 15 Hz on both axes. With the host
// stalling the servo thread meanwhile (the stalls landing in take-ups), no
// step may be lost and every setpoint must run.

#include <cstdio>

#include "draw.hpp"
#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

// Feasible by construction: X and Y dither by up to `dither_mm` around the
// start (second differences within a_max T^2), Z ramps up to `descent_mm_s`
// and descends.
std::vector<Setpoint> dithering_descent(const MachineProfile& p, const MachinePoint& start, double dither_mm,
                                        double descent_mm_s, double duration_s, std::mt19937_64& rng) {
  const double t = p.update_period_s();
  const std::int64_t period_ns = seconds_to_nanos(t).count();
  std::uniform_real_distribution<double> u(-dither_mm, dither_mm);
  std::vector<Setpoint> out;
  double z = start.z(), vz = 0.0;
  const auto n = static_cast<std::size_t>(duration_s / t);
  for (std::size_t k = 0; k <= n; ++k) {
    if (k > 0) {
      vz = std::max(-descent_mm_s, vz - p.axis[2].max_accel_mm_s2 * t);
      z += vz * t;
    }
    MachinePoint sp = start;
    if (k > 0) {
      const Eigen::Vector2d xy = telemill::testing::draw2(u, rng);
      sp = MachinePoint(start.x() + xy.x(), start.y() + xy.y(), z);
    }
    out.push_back(stream_setpoint(k, period_ns, sp));
  }
  return out;
}

TEST(HandTremor, DitherAtRestWithServoStallsCostsNoStep) {
  const MachineProfile profile = sherline();
  const double a_t2 = profile.axis[0].max_accel_mm_s2 * profile.update_period_s() * profile.update_period_s();
  const double dither_mm = 0.2 * a_t2;  // second differences up to 0.8 a_max T^2
  ASSERT_GT(dither_mm, 1.0 / profile.axis[0].steps_per_mm) << "the dither must reverse the compensation";
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    std::mt19937_64 rng(seed);
    Harness h(profile);
    const MachinePoint start(1.5, 0.5, 14.0);
    h.enable_and_home(start);
    const std::vector<Setpoint> sps = dithering_descent(profile, start, dither_mm, 1.1, 10.0, rng);
    const std::vector<Delivery> d = deliver(sps, h.now() + seconds_to_nanos(0.01), 0.002, rng);
    std::uniform_real_distribution<double> u01(0.0, 1.0), stall_s(0.002, 0.011);
    std::exponential_distribution<double> late_s(1.0 / 80e-6);
    std::size_t next = 0;
    std::uint64_t reversals = 0, stalls = 0;
    for (std::size_t k = 2; k < sps.size(); ++k) {
      for (int i = 0; i < 2; ++i) {
        const double d0 = sps[k - 1].p_M[i] - sps[k - 2].p_M[i], d1 = sps[k].p_M[i] - sps[k - 1].p_M[i];
        if (d0 * d1 < 0.0) ++reversals;
      }
    }
    double worst_lag = 0.0;
    while (h.now() < d.back().rx + seconds_to_nanos(1.0)) {
      while (next < d.size() && d[next].rx <= h.now()) {
        h.inbox().on_setpoint(d[next].sp, d[next].rx);
        ++next;
      }
      bool slewing = false;
      for (int i = 0; i < 2; ++i) slewing = slewing || h.core().backlash_slewing(i);
      if (slewing && u01(rng) < 0.003) {
        h.stall(stall_s(rng));  // the host stalls in the middle of a take-up
        ++stalls;
      } else {
        h.tick_late(std::min(late_s(rng), 0.00095));
      }
      for (int i = 0; i < 3; ++i) worst_lag = std::max(worst_lag, std::fabs(h.sim().axis(i).lag_full_steps()));
    }
    std::printf("seed %llu: %llu reversals in X and Y, %llu stalls in take-ups, worst field lead %.2f full steps\n",
                static_cast<unsigned long long>(seed), static_cast<unsigned long long>(reversals),
                static_cast<unsigned long long>(stalls), worst_lag);
    EXPECT_GT(reversals, 200u) << "seed " << seed << ": the dither did not exercise the compensation";
    EXPECT_GT(stalls, 10u) << "seed " << seed;
    EXPECT_EQ(h.counters().steps_lost, 0u) << "seed " << seed;
    EXPECT_EQ(h.counters().executed, sps.size()) << "seed " << seed;
    EXPECT_EQ(h.counters().rejected_total, 0u) << "seed " << seed;
  }
}

}  // namespace
}  // namespace telemill::machine_site::test

namespace telemill::machine_site::test {
namespace {

// Seen in the 60 s demo on a quiet host: the VM held the servo thread off in
// clusters (a late cycle, then the next one microseconds after it, several
// times within a few milliseconds). Each late cycle hands the catch-up the
// generator's rate; each cycle that follows too soon must advance the slews
// by the time that really passed, or the next late cycle hands back a rate
// twice as high. In the demo the rate wound up from 0.6 to 23.6 mm/s (the
// axis limit is 1.4) and the axis lost 80 steps.
TEST(HandTremor, ClusteredStallsDoNotWindUpTheStepGenerator) {
  const MachineProfile profile = sherline();
  const double a_t2 = profile.axis[0].max_accel_mm_s2 * profile.update_period_s() * profile.update_period_s();
  const CoreConfig cfg_default;
  // The fastest a target can move: the path, the backlash take-up and the
  // catch-up, each at its own speed bound.
  double bound_mm_s = 0.0;
  for (const AxisProfile& a : profile.axis) {
    bound_mm_s = std::max(bound_mm_s, a.max_speed_mm_s * (1.0 + cfg_default.backlash_speed_fraction +
                                                          cfg_default.catchup_speed_fraction));
  }
  double worst_rate = 0.0;
  std::uint64_t worst_lost = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937_64 rng(seed);
    CoreConfig cfg;
    cfg.fault_on_lost_steps = false;
    Harness h(profile, cfg);
    const MachinePoint start(25.0, 12.5, 14.0);
    h.enable_and_home(start);
    const std::vector<Setpoint> sps = dithering_descent(profile, start, 0.2 * a_t2, 0.3, 20.0, rng);
    const std::vector<Delivery> d = deliver(sps, h.now() + seconds_to_nanos(0.01), 0.002, rng);
    std::uniform_real_distribution<double> u01(0.0, 1.0), stall_s(0.001, 0.012);
    std::uniform_int_distribution<int> burst(3, 10), gap_ticks(0, 2);
    std::size_t next = 0;
    int burst_left = 0;
    while (h.now() < d.back().rx + seconds_to_nanos(1.0)) {
      while (next < d.size() && d[next].rx <= h.now()) {
        h.inbox().on_setpoint(d[next].sp, d[next].rx);
        ++next;
      }
      if (burst_left == 0 && u01(rng) < 0.004) burst_left = burst(rng);  // a cluster every ~0.25 s
      if (burst_left > 0) {
        --burst_left;
        h.stall(stall_s(rng));  // late, and the next deadline may be microseconds away
        for (int k = gap_ticks(rng); k > 0; --k) h.tick();
      } else {
        h.tick();
      }
    }
    for (int i = 0; i < 3; ++i) worst_rate = std::max(worst_rate, h.sim().axis(i).max_field_rate_mm_s());
    worst_lost = std::max(worst_lost, h.counters().steps_lost);
    EXPECT_EQ(h.counters().executed, sps.size()) << "seed " << seed;
  }
  std::printf("fastest generator rate %.2f mm/s (bound %.2f), worst steps lost %llu\n", worst_rate, bound_mm_s,
              static_cast<unsigned long long>(worst_lost));
  EXPECT_LE(worst_rate, 1.2 * bound_mm_s);
  EXPECT_EQ(worst_lost, 0u);
}

}  // namespace
}  // namespace telemill::machine_site::test
