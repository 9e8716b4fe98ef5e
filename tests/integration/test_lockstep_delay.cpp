// The open-loop claim (thesis §3.3.1) in deterministic lock-step time: the
// link delay changes nothing the operator feels and nothing the machine does,
// only when it does it. At 0 s, 1.3 s (Moon) and 20 min (Mars) one way:
//   - the operator's force trace is the same, bit for bit;
//   - the machine's path is the same path, shifted by the delay (to 1 nm);
//   - the machine follows the virtual tool within the proxy bound.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "lockstep_system.hpp"
#include "proxy_bound.hpp"

namespace telemill::testing {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << p;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::filesystem::path scratch(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("telemill-lockstep-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(p);
  return p;
}

struct Runs {
  LockstepResult zero, moon, mars;
  std::filesystem::path dir_zero, dir_moon, dir_mars;
};

const Runs& runs() {
  static const Runs r = [] {
    Runs out;
    LockstepOptions o;
    o.task = "trace-bump";
    out.dir_zero = o.record_dir = scratch("zero");
    o.delay = Nanos{0};
    out.zero = run_lockstep(o);
    out.dir_moon = o.record_dir = scratch("moon");
    o.delay = std::chrono::milliseconds(1300);
    out.moon = run_lockstep(o);
    out.dir_mars = o.record_dir = scratch("mars");
    o.delay = std::chrono::minutes(20);
    out.mars = run_lockstep(o);
    return out;
  }();
  return r;
}

TEST(LockstepDelay, OperatorForceTraceIsBitForBitTheSameAtMoonAndMarsDelays) {
  const Runs& r = runs();
  const std::string zero = slurp(r.dir_zero / "haptic.csv");
  ASSERT_GT(zero.size(), 10000u) << "the haptic recording is suspiciously short";
  EXPECT_EQ(zero, slurp(r.dir_moon / "haptic.csv"));
  EXPECT_EQ(zero, slurp(r.dir_mars / "haptic.csv"));
}

TEST(LockstepDelay, StationSendsTheSameSetpointsWhateverTheDelay) {
  const Runs& r = runs();
  ASSERT_GT(r.zero.sent.size(), 100u);
  ASSERT_EQ(r.zero.sent.size(), r.moon.sent.size());
  ASSERT_EQ(r.zero.sent.size(), r.mars.sent.size());
  for (std::size_t k = 0; k < r.zero.sent.size(); ++k) {
    EXPECT_EQ(r.zero.sent[k].p_M, r.moon.sent[k].p_M) << k;
    EXPECT_EQ(r.zero.sent[k].p_M, r.mars.sent[k].p_M) << k;
  }
}

// The machine's table path at delay D, shifted back by D, is the path at 0.
// Not bit for bit: the drive's physics sees absolute machine time (0.3 s
// against 1200.3 s), whose rounding differs in the last ulp; 1 nm is eight
// orders of magnitude below a motor step.
void expect_same_path_shifted(const LockstepResult& a, const LockstepResult& b, Nanos delay) {
  std::size_t j = 0;
  std::size_t compared = 0;
  for (const auto& s : a.machine) {
    while (j < b.machine.size() && b.machine[j].t_ns < s.t_ns + delay.count()) ++j;
    if (j >= b.machine.size()) break;
    ASSERT_EQ(b.machine[j].t_ns, s.t_ns + delay.count());
    ASSERT_LE((s.table_p_M - b.machine[j].table_p_M).norm(), 1e-6)
        << "at t = " << static_cast<double>(s.t_ns) * 1e-9 << " s";
    ++compared;
  }
  EXPECT_GT(compared, a.machine.size() / 2);
}

TEST(LockstepDelay, MachinePathIsTheSamePathOnlyLater) {
  const Runs& r = runs();
  expect_same_path_shifted(r.zero, r.moon, std::chrono::milliseconds(1300));
  expect_same_path_shifted(r.zero, r.mars, std::chrono::minutes(20));
}

TEST(LockstepDelay, MachineExecutesEverySetpointAndLosesNoStep) {
  for (const LockstepResult* res : {&runs().zero, &runs().moon, &runs().mars}) {
    const MachineCounters& c = res->final_status.counters;
    EXPECT_EQ(c.received, res->sent.size());
    EXPECT_EQ(c.executed, res->sent.size());
    EXPECT_EQ(c.rejected_total, 0u);
    EXPECT_EQ(c.steps_lost, 0u);
    EXPECT_GT(c.steps_commanded, 1000u) << "the machine hardly moved: the test would prove nothing";
  }
}

TEST(LockstepDelay, MachineFollowsTheVirtualToolWithinTheProxyBound) {
  const LockstepResult& r = runs().zero;
  const MachineProfile profile = machine_profile_by_name("sherline-2001");
  // Outside backlash take-ups the table is within the proxy bound of the
  // path (docs/proxy-bound.md), and the path is the virtual tool's.
  const double bound_mm = proxy_bound_mm("sherline-2001");
  EXPECT_LE(r.final_status.max_tracking_error_mm, bound_mm);
  const double servo_s = 1e-3;

  // Independently of the machine's own figure: find the playout offset from
  // the first commanded motion and compare the commanded path at each knot
  // (the table adds the bound above, and backlash take-ups).
  const Setpoint& first = r.sent.front();
  std::int64_t offset_ns = -1;
  for (std::size_t i = 0; i < r.sent.size() && offset_ns < 0; ++i) {
    if (r.sent[i].p_M == first.p_M) continue;
    for (const auto& m : r.machine) {
      if (!(m.commanded_p_M == first.p_M)) {
        offset_ns = m.t_ns - r.sent[i - 1].source_time_ns;
        break;
      }
    }
  }
  ASSERT_GT(offset_ns, 0);
  double worst = 0.0;
  std::size_t j = 0;
  for (const Setpoint& sp : r.sent) {
    const std::int64_t t_play = sp.source_time_ns + offset_ns;
    while (j + 1 < r.machine.size() && r.machine[j + 1].t_ns <= t_play) ++j;
    worst = std::max(worst, (r.machine[j].commanded_p_M - sp.p_M).norm());
  }
  // The offset found is late by up to one servo period, and the knot falls
  // between two servo samples: at most two servo periods of travel.
  EXPECT_LE(worst, 2.0 * std::sqrt(3.0) * profile.axis[0].max_speed_mm_s * servo_s + 1e-9);
  RecordProperty("worst_knot_error_um", std::to_string(worst * 1e3));
}

}  // namespace
}  // namespace telemill::testing
