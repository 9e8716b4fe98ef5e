// The hold stays on the path the operator station proved free: the station
// commits a setpoint only if discrete braking from it (brake_step, one step
// per stream period) stops outside the stencil, so the machine, which cannot
// see the stencil, finishes the segment in progress and then plays exactly
// those braking steps. Streams from the station's own analysis step approach
// an obstacle at speed and are cut at every setpoint, by starvation (on a
// knot) and by feed hold (on a knot and mid-segment).

#include <array>
#include <memory>
#include <string>

#include "support.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/core/speed_limit.hpp"

namespace telemill::machine_site::test {
namespace {

// A whole number of servo periods, so holds can begin exactly on a knot.
constexpr std::int64_t kPeriodNs = 20'000'000;
constexpr double kPeriodS = static_cast<double>(kPeriodNs) / 1e9;
constexpr double kLatencyS = 0.1;

struct Approach {
  std::shared_ptr<const Stencil> stencil;
  MachinePoint start_M;
  std::vector<Setpoint> sps;
  std::vector<bool> braked;  // per setpoint: the station's braking guard shaped its step
};

// The station's virtual tool driven from rest at start toward target.
Approach approach(const MachineProfile& profile, const std::string& scene, int n) {
  const AnalyticSceneInfo info = analytic_scene_info(scene, profile);
  Approach a;
  a.stencil = make_analytic_scene(info);
  MachinePoint target;
  if (info.has_wall) {
    const double y = 0.5 * (info.wall_min_M.y() + info.wall_max_M.y());
    const double z = 0.5 * (info.wall_min_M.z() + info.wall_max_M.z());
    a.start_M = MachinePoint(info.wall_min_M.x() - info.tool.radius_mm - 2.5, y, z);
    target = MachinePoint(info.wall_max_M.x() + 10.0, y + 3.0, z - 1.0);
  } else {
    const MachinePoint c = info.sphere_centre_M;
    const double r = info.sphere_radius_mm + info.tool.radius_mm;
    a.start_M = MachinePoint(c.x() - r - 2.5, c.y() + 0.3, c.z());
    target = MachinePoint(c.x() + r + 5.0, c.y() + 1.0, c.z() - 0.5);
  }
  const VirtualToolModel model(profile, a.stencil, ContactModel::sliding);
  const double period_s = static_cast<double>(kPeriodNs) / 1e9;
  VirtualTool vt;
  vt.p_M = a.start_M;
  EXPECT_EQ(model.check_state(vt, period_s), Status::ok) << scene << ": start must be free";
  for (int k = 0; k <= n; ++k) {
    if (k > 0) {
      EXPECT_EQ(model.step(target, period_s, vt), Status::ok);
    }
    a.braked.push_back(k > 0 && vt.has(kBraking));
    Setpoint sp;
    sp.machine_id = 1;
    sp.session_id = 1;
    sp.sequence = static_cast<std::uint64_t>(k + 1);
    sp.period_ns = kPeriodNs;
    sp.source_time_ns = static_cast<std::int64_t>(k) * kPeriodNs;
    sp.p_M = vt.p_M;
    a.sps.push_back(sp);
  }
  return a;
}

// Where discrete braking from setpoint k stops, summed as the station sums it.
Eigen::Vector3d brake_stop(const MachineProfile& profile, const std::vector<Setpoint>& sps, std::size_t k,
                           std::vector<Eigen::Vector3d>* steps = nullptr) {
  Eigen::Vector3d p = sps[k].p_M.v;
  if (k == 0) return p;
  const StepLimits lim =
      make_step_limits(profile.max_speed_mm_s(), profile.max_accel_mm_s2(), static_cast<double>(kPeriodNs) / 1e9);
  Eigen::Vector3d s = sps[k].p_M.v - sps[k - 1].p_M.v;
  if (steps != nullptr) steps->push_back(s);
  for (s = brake_step(s, lim.max_dstep_mm); s != Eigen::Vector3d::Zero(); s = brake_step(s, lim.max_dstep_mm)) {
    p += s;
    if (steps != nullptr) steps->push_back(s);
  }
  return p;
}

enum class Cut { starve, hold_on_knot, hold_mid_segment };

// Runs the stream, cut after setpoint c, and checks the hold.
void check_cut(const MachineProfile& profile, const Approach& a, std::size_t c, Cut how) {
  SCOPED_TRACE(testing::Message() << "cut " << c << " mode " << static_cast<int>(how));
  CoreConfig cfg;
  cfg.playout_latency_s = kLatencyS;
  Harness h(profile, cfg);
  h.enable_and_home(a.start_M);
  const MonoTime t0 = h.now();
  std::vector<Delivery> d;
  for (const Setpoint& sp : a.sps) d.push_back({sp, t0 + Nanos{sp.source_time_ns}});
  const std::int64_t play0 = t0.ns + seconds_to_nanos(kLatencyS).count();
  std::size_t k = c;  // the setpoint the hold finishes at
  if (how == Cut::starve) {
    d.resize(c + 1);
    // Up to the tick that evaluates p_c's playout time: still streaming.
    h.play(d, MonoTime{play0 + static_cast<std::int64_t>(c) * kPeriodNs - h.period().count()});
    ASSERT_EQ(h.core().state(), MachineState::running);
  } else {
    const std::int64_t into = how == Cut::hold_on_knot ? 0 : kPeriodNs / 2 + 3'000'000;
    const MonoTime at{play0 + static_cast<std::int64_t>(c - 1) * kPeriodNs + into};
    h.play(d, at);
    ASSERT_EQ(h.now(), at);
    ASSERT_EQ(h.core().state(), MachineState::running);
    h.command(CommandType::feed_hold);
    ASSERT_EQ(h.core().state(), MachineState::hold);
    k = how == Cut::hold_on_knot ? c - 1 : c;
  }
  std::vector<Eigen::Vector3d> steps;
  const Eigen::Vector3d stop = brake_stop(profile, a.sps, k, &steps);
  const Eigen::Vector3d from = a.sps[k > 0 ? k - 1 : 0].p_M.v;
  const Eigen::Vector3d line = stop - from;

  // Every servo tick until at rest: free, on the segment the station
  // checked, within the speed and acceleration limits.
  const Eigen::Vector3d v_max = profile.max_speed_mm_s();
  const Eigen::Vector3d dv_max = profile.max_accel_mm_s2() * (static_cast<double>(kPeriodNs) / 1e9);
  MachineVec v_prev = h.core().commanded_v_M();
  int ticks = 0;
  for (; ticks < 2000 && !(h.core().state() == MachineState::hold && h.core().commanded_v_M().norm() == 0.0 &&
                           h.core().commanded_p_M().v == stop);
       ++ticks) {
    h.tick();
    const MachinePoint p = h.core().commanded_p_M();
    const MachineVec v = h.core().commanded_v_M();
    ASSERT_FALSE(a.stencil->collides(p)) << "hold entered the stencil at " << p.v.transpose();
    if (line.norm() > 0.0) {
      const double f = (p.v - from).dot(line) / line.squaredNorm();
      EXPECT_GE(f, -1e-12);
      EXPECT_LE(f, 1.0 + 1e-12);
      EXPECT_LE((p.v - from - line * f).norm(), 1e-9) << "off the braking segment";
    }
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::fabs(v[i]), v_max[i] * (1 + 1e-9)) << "axis " << i;
      EXPECT_LE(std::fabs(v[i] - v_prev[i]), dv_max[i] * (1 + 1e-9) + 1e-12) << "axis " << i;
    }
    v_prev = v;
  }
  h.run_for(0.05);  // and it stays there
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_LE((h.core().commanded_p_M().v - stop).norm(), 1e-9);
  EXPECT_EQ(h.core().commanded_v_M().norm(), 0.0);
  EXPECT_EQ(h.core().status().last_sequence, a.sps[k].sequence) << "the segment in progress is finished";
  // The hold's knots (the last stream step, then the braking steps) keep
  // the stream's per-axis limits too.
  for (std::size_t j = 0; j < steps.size(); ++j) {
    const Eigen::Vector3d next = j + 1 < steps.size() ? steps[j + 1] : Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::fabs(steps[j][i]), v_max[i] * kPeriodS * (1 + 1e-9));
      EXPECT_LE(std::fabs(next[i] - steps[j][i]), dv_max[i] * kPeriodS * (1 + 1e-9));
    }
  }
}

void check_scene(const std::string& scene) {
  const MachineProfile profile = sherline();
  const Approach a = approach(profile, scene, 120);
  // The tool must actually reach the obstacle at speed and be braked by the
  // guard, or the test proves nothing.
  EXPECT_TRUE(std::find(a.braked.begin(), a.braked.end(), true) != a.braked.end());
  double top_speed = 0.0;
  for (std::size_t k = 1; k < a.sps.size(); ++k) {
    top_speed = std::max(top_speed, (a.sps[k].p_M - a.sps[k - 1].p_M).norm() / kPeriodS);
  }
  EXPECT_GT(top_speed, 0.9 * profile.max_speed_mm_s().minCoeff());
  // Every setpoint is a cut; where the guard is braking (the tight places)
  // in all three ways, elsewhere one way in turn, to keep the run short.
  for (std::size_t c = 1; c < a.sps.size(); ++c) {
    const bool tight = a.braked[c - 1] || a.braked[c] || (c + 1 < a.sps.size() && a.braked[c + 1]);
    for (const Cut how : {Cut::starve, Cut::hold_on_knot, Cut::hold_mid_segment}) {
      if (tight || static_cast<std::size_t>(how) == c % 3) check_cut(profile, a, c, how);
      if (testing::Test::HasFatalFailure()) return;
    }
  }
}

TEST(HoldPath, ThinWallEveryCutStopsOnTheStationsBrakingSegment) {
  check_scene("thin-wall");
}
TEST(HoldPath, BumpBallEveryCutStopsOnTheStationsBrakingSegment) {
  check_scene("bump-ball");
}

TEST(HoldPath, HoldBeforeTheFirstSegmentMovesNothing) {
  const MachineProfile profile = sherline();
  const Approach a = approach(profile, "thin-wall", 10);
  CoreConfig cfg;
  cfg.playout_latency_s = kLatencyS;
  Harness h(profile, cfg);
  h.enable_and_home(a.start_M);
  const MonoTime t0 = h.now();
  std::vector<Delivery> d;
  for (const Setpoint& sp : a.sps) d.push_back({sp, t0 + Nanos{sp.source_time_ns}});
  h.play(d, t0 + seconds_to_nanos(0.5 * kLatencyS));  // first playout time not reached
  ASSERT_EQ(h.core().state(), MachineState::running);
  h.command(CommandType::feed_hold);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  h.run_for(0.5);
  EXPECT_EQ(h.core().commanded_p_M().v, a.start_M.v);
  EXPECT_EQ(h.core().commanded_v_M().norm(), 0.0);
  EXPECT_TRUE(h.command(CommandType::resume).accepted) << "at rest at once";
}

TEST(HoldPath, EstopStillStopsAtOnce) {
  const MachineProfile profile = sherline();
  const Approach a = approach(profile, "thin-wall", 60);
  CoreConfig cfg;
  cfg.playout_latency_s = kLatencyS;
  Harness h(profile, cfg);
  h.enable_and_home(a.start_M);
  const MonoTime t0 = h.now();
  std::vector<Delivery> d;
  for (const Setpoint& sp : a.sps) d.push_back({sp, t0 + Nanos{sp.source_time_ns}});
  h.play(d, t0 + seconds_to_nanos(kLatencyS + 0.5 + 0.007));
  ASSERT_GT(h.core().commanded_v_M().norm(), 0.0);
  const MachinePoint at = h.core().commanded_p_M();
  h.command(CommandType::estop);
  EXPECT_EQ(h.core().state(), MachineState::estop);
  h.run_for(0.2);
  EXPECT_EQ(h.core().commanded_p_M().v, at.v);
  EXPECT_EQ(h.core().commanded_v_M().norm(), 0.0);
}

}  // namespace
}  // namespace telemill::machine_site::test
