// The proxy contract, tested: random feasible streams at random link delay,
// jitter and playout latency are followed with no lost step and the table
// within one step of the virtual tool delayed by the latency (plus the
// backlash when compensation is off, plus the take-up of a reversal while the
// compensation slews). The same generator with limits above the machine's
// real capability loses steps: the argument for modelling the machine.

#include <cstdio>

#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

struct Trial {
  double latency_s;
  double jitter_s;
  double delay_s;
};

Trial random_trial(const MachineProfile& p, std::mt19937_64& rng) {
  const double t = p.update_period_s();
  std::uniform_real_distribution<double> lat(t + 0.05, 0.5);
  Trial tr{};
  tr.latency_s = lat(rng);
  std::uniform_real_distribution<double> jit(0.0, 0.8 * (tr.latency_s - t - 0.003));
  tr.jitter_s = jit(rng);
  std::uniform_real_distribution<double> del(0.0, 3.0);
  tr.delay_s = del(rng);
  return tr;
}

MachinePoint random_start(const MachineProfile& p, std::mt19937_64& rng) {
  std::array<double, 3> c{};
  for (std::size_t i = 0; i < 3; ++i) {
    const double span = p.axis[i].max_mm - p.axis[i].min_mm;
    std::uniform_real_distribution<double> u(p.axis[i].min_mm + 0.3 * span, p.axis[i].max_mm - 0.3 * span);
    c[i] = u(rng);
  }
  return MachinePoint(c[0], c[1], c[2]);
}

struct Outcome {
  double worst_steps{0.0};        // outside take-up windows, in motor steps
  double worst_over_bound{-1e9};  // worst of (error - bound), steps
  std::array<double, 3> worst_axis{};
  double worst_takeup_mm{-1e9};  // inside them
  std::uint64_t lost{0};
  MachineState state{MachineState::disabled};
  std::uint64_t rejected{0};
};

Outcome run_trial(const MachineProfile& profile, const StreamSpec& spec, bool comp, bool fault_on_lost,
                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Trial tr = random_trial(profile, rng);
  CoreConfig cfg;
  cfg.playout_latency_s = tr.latency_s;
  cfg.backlash_compensation = comp;
  cfg.fault_on_lost_steps = fault_on_lost;
  Harness h(profile, cfg);
  const MachinePoint start = random_start(profile, rng);
  h.enable_and_home(start);
  const std::vector<Setpoint> sps = feasible_stream(spec, start, rng);
  const MonoTime first_rx = h.now() + seconds_to_nanos(tr.delay_s);
  const std::vector<Delivery> d = deliver(sps, first_rx, tr.jitter_s, rng);
  const ReferencePath ref(sps, d.front().rx, tr.latency_s);
  std::array<double, 3> step_mm{};
  for (int i = 0; i < 3; ++i) step_mm[static_cast<std::size_t>(i)] = 1.0 / h.sim().axis(i).steps_per_mm();
  // One step, plus the step generator's chord across a setpoint inside one
  // servo period (a_max T T_s / 4), plus the motor's following error
  // (docs/proxy-bound.md).
  std::array<double, 3> bound{};
  const double servo_s = to_seconds(h.period());
  for (std::size_t i = 0; i < 3; ++i) {
    const StepperAxisParams& a = h.sim().config().axis[i];
    const double chord_steps = spec.a_max[i] * spec.period_s * servo_s / 4.0 * a.steps_per_mm();
    bound[i] = 1.0 + chord_steps + following_error_steps(a, spec.a_max[i], spec.period_s);
  }
  Outcome out;
  std::array<MonoTime, 3> last_slew{MonoTime{INT64_MIN / 2}, MonoTime{INT64_MIN / 2}, MonoTime{INT64_MIN / 2}};
  h.play(d, ref.end() + seconds_to_nanos(0.5), [&](MonoTime t) {
    if (h.core().state() != MachineState::running) return;
    const DriveFeedback& fb = h.core().feedback();
    const MachinePoint x = ref.at(t);
    for (int i = 0; i < 3; ++i) {
      const auto u = static_cast<std::size_t>(i);
      double err = std::fabs(fb.axis[u].table_mm - x[i]);
      // Without compensation the table trails the motor by up to half the gap.
      if (!comp) err = std::max(0.0, err - 0.5 * h.sim().config().axis[u].backlash_mm);
      // The take-up ends with the screw meeting the nut (a plastic impact);
      // the rotor's swing after it has decayed 5 ms later (time constant
      // 1 / (zeta w_n) below 2.5 ms for these drives).
      if (comp && h.core().backlash_slewing(i)) last_slew[u] = t;
      if (comp && t - last_slew[u] < seconds_to_nanos(0.005)) {
        out.worst_takeup_mm =
            std::max(out.worst_takeup_mm, err - h.sim().config().axis[u].backlash_mm - bound[u] * step_mm[u]);
      } else {
        out.worst_steps = std::max(out.worst_steps, err / step_mm[u]);
        out.worst_over_bound = std::max(out.worst_over_bound, err / step_mm[u] - bound[u]);
        out.worst_axis[u] = std::max(out.worst_axis[u], err / step_mm[u]);
      }
    }
  });
  out.lost = h.counters().steps_lost;
  out.state = h.core().state();
  out.rejected = h.counters().rejected_total;
  for (std::size_t r = 0; r < kReasonCount; ++r) {
    if (h.counters().rejected[r] != 0) {
      std::printf("  rejected %s: %llu\n", std::string(to_string(static_cast<Reason>(r))).c_str(),
                  static_cast<unsigned long long>(h.counters().rejected[r]));
    }
  }
  for (std::size_t i = 0; i < 3; ++i) {
    if (out.worst_axis[i] > bound[i])
      std::printf("  axis %zu: %.3f steps > bound %.3f\n", i, out.worst_axis[i], bound[i]);
  }
  return out;
}

void check_followed(const MachineProfile& p, double duration_s, int trials, bool comp) {
  double worst = 0.0;
  for (int k = 0; k < trials; ++k) {
    const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(k);
    const Outcome o = run_trial(p, spec_from(p, duration_s), comp, true, seed);
    EXPECT_EQ(o.lost, 0u) << p.name << " seed " << seed;
    EXPECT_EQ(o.rejected, 0u) << p.name << " seed " << seed;
    EXPECT_LE(o.worst_over_bound, 0.0) << p.name << " seed " << seed << ": " << o.worst_steps << " steps";
    // While a reversal's gap is taken up the table may trail by up to the
    // gap, plus the bound above (docs/proxy-bound.md).
    EXPECT_LE(o.worst_takeup_mm, 0.0) << p.name << " seed " << seed;
    worst = std::max(worst, o.worst_steps);
  }
  std::printf("%s, compensation %s: worst |table - x_virtual(t - L)| %.3f steps over %d trials\n", p.name.c_str(),
              comp ? "on" : "off (half the gap subtracted)", worst, trials);
}

TEST(ProxyContract, SherlineFollowsFeasibleStreams) {
  check_followed(sherline(), 8.0, 16, true);
}
TEST(ProxyContract, SherlineWithoutCompensationWithinBacklash) {
  check_followed(sherline(), 8.0, 6, false);
}
TEST(ProxyContract, RouterFollowsFeasibleStreams) {
  check_followed(router(), 4.0, 12, true);
}
TEST(ProxyContract, RouterWithoutCompensationWithinBacklash) {
  check_followed(router(), 4.0, 4, false);
}

TEST(ProxyContract, LimitsAboveTheMachinesCapabilityLoseSteps) {
  // The operator side believes the Sherline can do 30x its speed and 100x its
  // acceleration; the stream is still "feasible" for those limits.
  MachineProfile believed = sherline();
  for (AxisProfile& a : believed.axis) {
    a.max_speed_mm_s *= 30.0;
    a.max_accel_mm_s2 *= 100.0;
  }
  int losing = 0;
  const int trials = 4;
  for (int k = 0; k < trials; ++k) {
    const Outcome o = run_trial(believed, spec_from(believed, 4.0), true, false, 2000 + static_cast<std::uint64_t>(k));
    EXPECT_EQ(o.rejected, 0u) << "the machine accepts these: they are within the (wrong) limits";
    if (o.lost > 0) ++losing;
    std::printf("believed 42 mm/s, 1400 mm/s^2: %llu steps lost, worst error %.1f steps\n",
                static_cast<unsigned long long>(o.lost), o.worst_steps);
    EXPECT_GT(o.worst_steps, 16.0) << "the table is far from where the station thinks";
  }
  EXPECT_EQ(losing, trials);
  // With the default fault_on_lost_steps the machine stops and says why.
  const Outcome o = run_trial(believed, spec_from(believed, 4.0), true, true, 2000);
  EXPECT_EQ(o.state, MachineState::fault);
}

}  // namespace
}  // namespace telemill::machine_site::test
