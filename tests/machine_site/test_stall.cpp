// A host stall of the servo thread (seen on shared build hosts: 10 to 100 ms
// while compilers run) must cost neither a step nor the path. During the
// stall the step generator keeps its last rate; the path meanwhile may have
// turned a corner, so when the servo comes back the generator is off the path
// by up to the path's change of velocity times the stall. Closing that gap in
// one servo period would ask the motor for a jump of speed it cannot follow.

#include <cstdio>

#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

struct StallOutcome {
  std::uint64_t lost{0};
  std::uint64_t executed{0};
  MachineState state{MachineState::disabled};
  double worst_settled_steps{0.0};       // outside the recovery windows
  double worst_excursion_mm{0.0};        // inside them
  double worst_over_allowance_mm{-1e9};  // excursion minus what the stall explains
  std::size_t setpoints{0};
  bool slip_records_match{true};  // an axis has a first-slip record exactly when it lost steps
};

constexpr double kRecoveryS = 0.15;

StallOutcome run_with_stalls(const CoreConfig& cfg, const std::vector<double>& stalls_s, std::uint64_t seed) {
  const MachineProfile profile = sherline();
  std::mt19937_64 rng(seed);
  Harness h(profile, cfg);
  std::array<double, 3> mid{};
  for (std::size_t i = 0; i < 3; ++i) mid[i] = 0.5 * (profile.axis[i].min_mm + profile.axis[i].max_mm);
  const MachinePoint start(mid[0], mid[1], mid[2]);
  h.enable_and_home(start);
  const StreamSpec spec = spec_from(profile, 2.0 + 0.6 * static_cast<double>(stalls_s.size()));
  const std::vector<Setpoint> sps = feasible_stream(spec, start, rng);
  const std::vector<Delivery> d = deliver(sps, h.now() + seconds_to_nanos(0.01), 0.002, rng);
  const ReferencePath ref(sps, d.front().rx, cfg.playout_latency_s);
  const double step_mm = 1.0 / h.sim().axis(0).steps_per_mm();

  // Stalls every 0.6 s once the path is under way, each at a random phase.
  std::vector<MonoTime> stall_at;
  std::uniform_real_distribution<double> phase(0.0, 0.3);
  for (std::size_t k = 0; k < stalls_s.size(); ++k) {
    stall_at.push_back(d.front().rx +
                       seconds_to_nanos(cfg.playout_latency_s + 1.0 + 0.6 * static_cast<double>(k) + phase(rng)));
  }

  StallOutcome out;
  std::size_t next_sp = 0;
  std::size_t next_stall = 0;
  MonoTime recovering_until{INT64_MIN};
  double allowance_mm = 0.0;
  double excursion_mm = 0.0;
  const MonoTime until = ref.end() + seconds_to_nanos(0.5);
  while (h.now() < until) {
    // Setpoints arrive on the transport thread whatever the servo does.
    while (next_sp < d.size() && d[next_sp].rx <= h.now()) {
      h.inbox().on_setpoint(d[next_sp].sp, d[next_sp].rx);
      ++next_sp;
    }
    MonoTime t = h.now();
    if (next_stall < stall_at.size() && t >= stall_at[next_stall]) {
      const double s = stalls_s[next_stall++];
      while (next_sp < d.size() && d[next_sp].rx <= t + seconds_to_nanos(s)) {
        h.inbox().on_setpoint(d[next_sp].sp, d[next_sp].rx);
        ++next_sp;
      }
      h.stall(s);
      t = h.now() - h.period();
      recovering_until = t + seconds_to_nanos(kRecoveryS);
      // While the generator coasts, the path's speed changes by at most
      // a_max (s + T) (a knot may fall just before the stall); after the
      // coast ends the motor stands while the path goes on at up to v_max.
      const double coast_s = std::min(s, StepperAxisSim::kCoastS);
      allowance_mm = profile.axis[0].max_accel_mm_s2 * (coast_s + spec.period_s) * coast_s +
                     profile.axis[0].max_speed_mm_s * (s - coast_s) + 3.0 * step_mm;
      excursion_mm = 0.0;
    } else {
      h.tick();
    }
    if (h.core().state() != MachineState::running) continue;
    const DriveFeedback& fb = h.core().feedback();
    const MachinePoint x = ref.at(t);
    double err_mm = 0.0;
    for (std::size_t i = 0; i < 3; ++i)
      err_mm = std::max(err_mm, std::fabs(fb.axis[i].table_mm - x[static_cast<int>(i)]));
    bool takeup = false;
    for (int i = 0; i < 3; ++i) takeup = takeup || h.core().backlash_slewing(i);
    if (t < recovering_until) {
      if (takeup) continue;
      excursion_mm = std::max(excursion_mm, err_mm);
      out.worst_excursion_mm = std::max(out.worst_excursion_mm, err_mm);
      out.worst_over_allowance_mm = std::max(out.worst_over_allowance_mm, excursion_mm - allowance_mm);
    } else if (!takeup) {
      out.worst_settled_steps = std::max(out.worst_settled_steps, err_mm / step_mm);
    }
  }
  out.lost = h.counters().steps_lost;
  for (int i = 0; i < 3; ++i) {
    const StepperAxisSim& a = h.sim().axis(i);
    const SlipRecord& r = a.first_slip();
    if (r.seen != (a.steps_lost() > 0)) out.slip_records_match = false;
    // Just after a slip the field leads the rotor by about half an
    // electrical period (2 full steps) or more.
    if (r.seen && !(std::fabs(r.lag_full_steps) >= 1.0)) out.slip_records_match = false;
  }
  out.executed = h.counters().executed;
  out.state = h.core().state();
  std::printf(
      "seed %llu: lost %llu, executed %llu of %zu, worst excursion %.4f mm (%.4f mm over what the "
      "stall explains), "
      "settled %.2f steps, state %s\n",
      static_cast<unsigned long long>(seed), static_cast<unsigned long long>(out.lost),
      static_cast<unsigned long long>(out.executed), sps.size(), out.worst_excursion_mm, out.worst_over_allowance_mm,
      out.worst_settled_steps, std::string(to_string(out.state)).c_str());
  out.setpoints = sps.size();
  return out;
}

const std::vector<double> kStalls{0.010, 0.020, 0.030, 0.050, 0.080, 0.100, 0.150, 0.200, 0.300};

TEST(ServoStall, CostsNoStepAndTheMachineReturnsToThePath) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const StallOutcome o = run_with_stalls(CoreConfig{}, kStalls, seed);
    EXPECT_EQ(o.lost, 0u) << "seed " << seed;
    EXPECT_EQ(o.executed, o.setpoints) << "seed " << seed;
    // The stream has ended: the machine holds at its last point.
    EXPECT_EQ(o.state, MachineState::hold) << "seed " << seed;
    EXPECT_LE(o.worst_over_allowance_mm, 0.0) << "seed " << seed;
    // Back within the proxy bound once the catch-up is over.
    EXPECT_LE(o.worst_settled_steps, 3.0) << "seed " << seed;
  }
}

TEST(ServoStall, ClosingTheGapInOnePeriodLosesSteps) {
  // What the catch-up exists for: with bounds so high that the gap closes in
  // the first period after the stall, the motor is pulled out of step.
  CoreConfig cfg;
  cfg.catchup_speed_fraction = 1e6;
  cfg.catchup_accel_fraction = 1e9;
  cfg.fault_on_lost_steps = false;
  int losing = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const StallOutcome o = run_with_stalls(cfg, kStalls, seed);
    if (o.lost > 0) ++losing;
    EXPECT_TRUE(o.slip_records_match) << "seed " << seed;
  }
  EXPECT_GE(losing, 4);
}

}  // namespace
}  // namespace telemill::machine_site::test
