// The machine's part guard: known poses for each tool on an analytic and a
// mesh part, the inbox that runs it on every setpoint (first points, the
// braking after a move, refusals forwarded to the core), and the replay
// regression: a feasible stream descending into the bump-ball sphere holds
// before the machine enters it.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "guard_support.hpp"
#include "telemill/core/speed_limit.hpp"
#include "telemill/machine_site/analytic_part_guard.hpp"
#include "telemill/machine_site/fcl_part_guard.hpp"
#include "telemill/machine_site/guarded_inbox.hpp"
#include "telemill/machine_site/path_monitor.hpp"
#include "telemill/machine_site/scene_guard.hpp"

namespace telemill::machine_site::test {
namespace {

MachinePoint P(double x, double y, double z) {
  return MachinePoint(x, y, z);
}

// ---------------------------------------------------------------- analytic

TEST(AnalyticGuard, BallOnTheBump) {
  const AnalyticSceneInfo s = analytic_scene_info("bump-ball", sherline());
  AnalyticPartGuard g(s);
  const MachinePoint c = s.sphere_centre_M;
  const double top = c.z() + s.sphere_radius_mm;  // the ball's tip touches the top here
  EXPECT_FALSE(g.check_point(P(c.x(), c.y(), top + 1e-3)).enters());
  EXPECT_FALSE(g.check_point(P(c.x(), c.y(), top)).enters()) << "touching is allowed";
  EXPECT_FALSE(g.check_point(P(c.x(), c.y(), top - 0.5e-6)).enters()) << "within the tolerance";
  const GuardVerdict in = g.check_point(P(c.x(), c.y(), top - 0.01));
  EXPECT_EQ(in.hit, GuardHit::part);
  EXPECT_NEAR(in.depth_mm, 0.01, 1e-9);
  // Over the top with clearance, and through it (both ends free).
  EXPECT_FALSE(g.check_move(P(c.x() - 8, c.y(), top + 0.5), P(c.x() + 8, c.y(), top + 0.5)).enters());
  const GuardVerdict chord = g.check_move(P(c.x() - 8, c.y(), top - 0.1), P(c.x() + 8, c.y(), top - 0.1));
  EXPECT_EQ(chord.hit, GuardHit::part);
  EXPECT_NEAR(chord.depth_mm, 0.1, 1e-6);
  // The tooling plane, far from the sphere.
  const GuardVerdict low = g.check_point(P(3.0, 3.0, s.plane_z_mm - 0.1));
  EXPECT_EQ(low.hit, GuardHit::plane);
  EXPECT_NEAR(low.depth_mm, 0.1, 1e-12);
  EXPECT_FALSE(g.check_point(P(3.0, 3.0, s.plane_z_mm)).enters());
  EXPECT_EQ(g.check_point(P(std::numeric_limits<double>::quiet_NaN(), 3.0, 9.0)).hit, GuardHit::non_finite);
}

TEST(AnalyticGuard, FlatOnTheBump) {
  const AnalyticSceneInfo s = analytic_scene_info("bump-flat", sherline());
  AnalyticPartGuard g(s);
  const MachinePoint c = s.sphere_centre_M;
  const double R = s.sphere_radius_mm, r = s.tool.radius_mm;
  EXPECT_FALSE(g.check_point(P(c.x(), c.y(), c.z() + R + 1e-3)).enters());
  EXPECT_EQ(g.check_point(P(c.x(), c.y(), c.z() + R - 0.01)).hit, GuardHit::part);
  // The flat bottom over the peak reaches it even off the axis.
  EXPECT_EQ(g.check_point(P(c.x() + 0.9 * r, c.y(), c.z() + R - 0.01)).hit, GuardHit::part);
  // The cutter's side at the equator.
  EXPECT_FALSE(g.check_point(P(c.x() + R + r + 0.01, c.y(), c.z())).enters());
  EXPECT_EQ(g.check_point(P(c.x() + R + r - 0.05, c.y(), c.z())).hit, GuardHit::part);
}

TEST(AnalyticGuard, BallThroughTheThinWall) {
  const AnalyticSceneInfo s = analytic_scene_info("thin-wall", sherline());
  AnalyticPartGuard g(s);
  const double xm = 0.5 * (s.wall_min_M.x() + s.wall_max_M.x());
  const double ym = 0.5 * (s.wall_min_M.y() + s.wall_max_M.y());
  const double z = 0.5 * (s.plane_z_mm + s.wall_max_M.z());
  const MachinePoint a = P(xm - 1.0, ym, z), b = P(xm + 1.0, ym, z);
  ASSERT_FALSE(g.check_point(a).enters());
  ASSERT_FALSE(g.check_point(b).enters());
  EXPECT_EQ(g.check_move(a, b).hit, GuardHit::part) << "both ends free, the move passes through";
  const double over = s.wall_max_M.z() + 1e-3;  // the tip just above the wall's top
  EXPECT_FALSE(g.check_move(P(xm - 1.0, ym, over), P(xm + 1.0, ym, over)).enters());
}

TEST(AnalyticGuard, BullNoseHasNoExactFunctionsAndSaysSo) {
  AnalyticSceneInfo s = analytic_scene_info("bump-ball", sherline());
  s.tool = ToolShape{ToolKind::bull_nose, 1.5, 0.5, 20.0};
  try {
    AnalyticPartGuard g(s);
    FAIL() << "constructed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bull-nose"), std::string::npos) << e.what();
  }
  EXPECT_THROW(AnalyticPartGuard(analytic_scene_info("bump-ball", sherline()), -0.1), std::invalid_argument);
}

// ---------------------------------------------------------------- mesh (FCL)

struct ToolCase {
  const char* name;
  ToolShape tool;
};

class MeshGuardTool : public ::testing::TestWithParam<ToolCase> {};

TEST_P(MeshGuardTool, KnownPosesOnASlab) {
  const ToolShape tool = GetParam().tool;
  FclPartGuard g({slab()}, tool, -100.0, "slab");
  ASSERT_GT(g.resolution_mm(), g.tolerance_mm());
  ASSERT_LT(g.resolution_mm(), 0.04);
  // On the top face: clear, within the tolerance, deeper than the resolution.
  EXPECT_FALSE(g.check_point(P(0, 0, 1e-3)).enters());
  EXPECT_FALSE(g.check_point(P(0, 0, 0.0)).enters()) << "touching";
  EXPECT_FALSE(g.check_point(P(0, 0, -0.01)).enters()) << "within the tolerance";
  EXPECT_EQ(g.check_point(P(0, 0, -0.05)).hit, GuardHit::part);
  // Sliding along the top face and down its side wall, as the station does.
  EXPECT_FALSE(g.check_move(P(-8, 2, 1e-4), P(8, -3, 1e-4)).enters());
  EXPECT_FALSE(g.check_move(P(10 + tool.radius_mm, 0, 3), P(10 + tool.radius_mm, 0, -3)).enters());
  // The side of the tool against the side wall, below the top.
  EXPECT_FALSE(g.check_point(P(10 + tool.radius_mm + 1e-3, 0, -2)).enters());
  EXPECT_EQ(g.check_point(P(10 + tool.radius_mm - 0.05, 0, -2)).hit, GuardHit::part);
  EXPECT_EQ(g.check_point(P(0, -10 - tool.radius_mm + 0.05, -2)).hit, GuardHit::part);
  // A move whose ends are both clear but which passes through the slab.
  EXPECT_EQ(g.check_move(P(-14, 0, -2), P(14, 0, -2)).hit, GuardHit::part);
  // A move descending onto the top: the end is in.
  EXPECT_EQ(g.check_move(P(1, 1, 2), P(1, 1, -0.1)).hit, GuardHit::part);
  // Tiny moves (shorter than the GJK's own resolution) are judged at their end.
  EXPECT_FALSE(g.check_move(P(2, 2, 1e-3), P(2, 2, 1e-3 - 1e-4)).enters());
  EXPECT_EQ(g.check_move(P(2, 2, -0.05 + 1e-4), P(2, 2, -0.05)).hit, GuardHit::part);
  EXPECT_EQ(g.gjk_failures(), 0u);
}

TEST_P(MeshGuardTool, ThinWallIsNotCrossed) {
  const ToolShape tool = GetParam().tool;
  // 0.2 mm thick, 30 mm tall: far thinner than the tool.
  FclPartGuard g({mesh::box_mesh({-0.1, -10, -4}, {0.1, 10, 26})}, tool, -100.0, "wall");
  const MachinePoint a = P(-3, 0, 0), b = P(3, 0, 0);
  ASSERT_FALSE(g.check_point(a).enters());
  ASSERT_FALSE(g.check_point(b).enters());
  EXPECT_EQ(g.check_move(a, b).hit, GuardHit::part);
  // Past its end, clear.
  EXPECT_FALSE(g.check_move(P(-3, 10 + tool.radius_mm + 0.01, 0), P(3, 10 + tool.radius_mm + 0.01, 0)).enters());
}

TEST_P(MeshGuardTool, ToolWhollyInsideTheSolidIsRefusedAtTheFirstPoint) {
  const ToolShape tool = GetParam().tool;
  FclPartGuard g({mesh::box_mesh({-100, -100, -100}, {100, 100, 0})}, tool, -1000.0, "block");
  const GuardVerdict v = g.check_point(P(0, 0, -60));
  EXPECT_EQ(v.hit, GuardHit::inside_solid);
  EXPECT_FALSE(g.check_point(P(0, 0, 1)).enters());
  EXPECT_FALSE(g.check_point(P(150, 0, -60)).enters()) << "beside the block";
}

TEST_P(MeshGuardTool, PlaneOfTheScene) {
  FclPartGuard g({slab()}, GetParam().tool, -3.0, "slab");
  const GuardVerdict v = g.check_move(P(30, 30, 1), P(30, 30, -3.5));
  EXPECT_EQ(v.hit, GuardHit::plane);
  EXPECT_NEAR(v.depth_mm, 0.5, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Tools, MeshGuardTool,
                         ::testing::Values(ToolCase{"ball", {ToolKind::ball, 1.5, 0.0, 30.0}},
                                           ToolCase{"flat", {ToolKind::flat, 1.5, 0.0, 30.0}},
                                           ToolCase{"bull_nose", {ToolKind::bull_nose, 1.5, 0.5, 30.0}}),
                         [](const ::testing::TestParamInfo<ToolCase>& i) { return std::string(i.param.name); });

TEST(MeshGuard, BullNoseCornerMeetsAnEdgeWhereAFlatEndMillWould) {
  // Tip 0.1 mm below the slab's top, axis 1.3 mm beyond its edge: the flat
  // end mill's sharp corner is 0.2 mm over the slab, the bull-nose's rounded
  // corner (0.5 mm) leaves the edge free.
  const MachinePoint p = P(10 + 1.3, 0, -0.1);
  FclPartGuard flat({slab()}, {ToolKind::flat, 1.5, 0.0, 30.0}, -100.0, "slab");
  FclPartGuard bull({slab()}, {ToolKind::bull_nose, 1.5, 0.5, 30.0}, -100.0, "slab");
  EXPECT_EQ(flat.check_point(p).hit, GuardHit::part);
  EXPECT_FALSE(bull.check_point(p).enters());
}

TEST(MeshGuard, BadOptionsAreRefusedByName) {
  const ToolShape ball{ToolKind::ball, 1.5, 0.0, 30.0};
  auto with = [&](FclGuardOptions o) { return FclPartGuard({slab()}, ball, -100.0, "slab", o); };
  EXPECT_THROW(with({-1.0, 32, 6}), std::invalid_argument);
  EXPECT_THROW(with({0.02, 3, 6}), std::invalid_argument);
  EXPECT_THROW(with({0.02, 32, 0}), std::invalid_argument);
  EXPECT_THROW(FclPartGuard({}, ball, -100.0, "none"), std::invalid_argument);
}

TEST(MeshGuard, SceneFileLoadsIntoTheFclGuard) {
  const MachineProfile p = sherline();
  const GuardedScene gs = load_guarded_scene(std::string(TELEMILL_CONFIG_DIR) + "/scenes/die-block.toml", p);
  ASSERT_NE(gs.guard, nullptr);
  ASSERT_NE(gs.stencil, nullptr);
  EXPECT_NE(gs.guard->describe().find("FCL"), std::string::npos) << gs.guard->describe();
  EXPECT_DOUBLE_EQ(gs.guard->tolerance_mm(), 0.02);
  const GuardedScene an = load_guarded_scene("bump-ball", p);
  EXPECT_NE(an.guard->describe().find("exact"), std::string::npos) << an.guard->describe();
  EXPECT_THROW(load_guarded_scene("no-such-scene", p), std::invalid_argument);
}

// ---------------------------------------------------------------- the inbox

TEST(GuardedInbox, BrakingStopIsWhereTheHoldStops) {
  const MachineProfile p = sherline();
  Harness h(p);
  AnalyticPartGuard guard(analytic_scene_info("plane", p));
  GuardedInbox in(h.core(), guard, p);
  const auto period_ns = static_cast<std::int64_t>(std::llround(p.update_period_s() * 1e9));
  const MachinePoint a = P(20, 10, 12), b = P(20.03, 10.01, 11.98);
  const MachinePoint stop = in.braking_stop(a, b, period_ns);
  // The core's hold: brake_step repeated from the last step.
  const StepLimits lim =
      make_step_limits(p.max_speed_mm_s(), p.max_accel_mm_s2(), static_cast<double>(period_ns) / 1e9);
  Eigen::Vector3d q = b.v, s = b.v - a.v;
  for (int i = 0; i < 1000 && s != Eigen::Vector3d::Zero(); ++i) {
    s = brake_step(s, lim.max_dstep_mm);
    q += s;
  }
  EXPECT_GT((q - b.v).norm(), 1e-3) << "the stop is beyond the setpoint";
  EXPECT_NEAR((stop.v - q).norm(), 0.0, 1e-8);
  EXPECT_GE((stop.v - a.v).norm(), (q - a.v).norm()) << "never short of the hold's stop";
  EXPECT_NEAR((stop.v - a.v).normalized().dot((b.v - a.v).normalized()), 1.0, 1e-12) << "on the move's line";
  EXPECT_EQ(in.braking_stop(a, a, period_ns).v, a.v);
  EXPECT_EQ(in.braking_stop(a, b, 0).v, b.v) << "no sane period: the core refuses it";
}

TEST(GuardedInbox, RefusesAMoveWhoseBrakingWouldEnterThePart) {
  const MachinePoint home = P(25.3, 12.3, 15.5);
  const MachineProfile p = sherline();
  Harness h(p);
  h.enable_and_home(home);
  const AnalyticSceneInfo bump = analytic_scene_info("bump-ball", p);
  AnalyticPartGuard guard(bump);
  GuardedInbox in(h.core(), guard, p);
  const auto period_ns = static_cast<std::int64_t>(std::llround(p.update_period_s() * 1e9));
  // Down at 1.2 mm/s (0.04 mm a period), reached from rest within the limits.
  std::vector<Setpoint> sps;
  MachinePoint q = home;
  double step = 0.0;
  for (std::size_t k = 0; k < 60; ++k) {
    sps.push_back(stream_setpoint(k, period_ns, q, 0, 1, 3));
    step = std::min(0.04, step + 0.01);
    q = P(q.x(), q.y(), q.z() - step);
  }
  std::size_t refused_at = sps.size();
  for (std::size_t k = 0; k < sps.size(); ++k) {
    const std::uint64_t before = in.counts().refused;
    in.on_setpoint(sps[k], h.now());
    h.tick();
    if (in.counts().refused > before) {
      refused_at = k;
      break;
    }
  }
  ASSERT_LT(refused_at, sps.size());
  // The refused setpoint's own move is free: its braking is not.
  EXPECT_FALSE(guard.check_move(sps[refused_at - 1].p_M, sps[refused_at].p_M).enters());
  EXPECT_TRUE(
      guard
          .check_move(sps[refused_at - 1].p_M, in.braking_stop(sps[refused_at - 1].p_M, sps[refused_at].p_M, period_ns))
          .enters());
  EXPECT_EQ(h.rejected(Reason::inside_stencil), 1u);
  GuardRefusal r;
  ASSERT_TRUE(in.pop_refusal(r));
  EXPECT_EQ(r.sequence, sps[refused_at].sequence);
  EXPECT_FALSE(r.first_point);
  EXPECT_EQ(r.hit, GuardHit::part);
  EXPECT_GT(r.depth_mm, 0.0);
  EXPECT_FALSE(in.pop_refusal(r));
  const GuardCounts c = in.counts();
  EXPECT_EQ(c.first_points, 1u);
  EXPECT_EQ(c.passed, refused_at);
}

TEST(GuardedInbox, FirstPointsAndForgottenStreams) {
  const MachineProfile p = sherline();
  Harness h(p);
  const AnalyticSceneInfo bump = analytic_scene_info("bump-ball", p);
  AnalyticPartGuard guard(bump);
  GuardedInbox in(h.core(), guard, p);
  // A first point inside the sphere is refused; one outside passes.
  Setpoint sp = stream_setpoint(0, 33'333'333, bump.sphere_centre_M, 0, 1, 100);
  in.on_setpoint(sp, h.now());
  EXPECT_EQ(in.counts().refused, 1u);
  // Sessions 1..9 take the eight slots: the first one is dropped from them.
  for (std::uint64_t s = 1; s <= GuardedInbox::kSlots + 1; ++s) {
    in.on_setpoint(stream_setpoint(0, 33'333'333, P(5, 5, 20), 0, 1, s), h.now());
  }
  EXPECT_EQ(in.counts().passed, GuardedInbox::kSlots + 1);
  // Its next setpoint cannot be checked against a point the guard no longer has.
  in.on_setpoint(stream_setpoint(1, 33'333'333, P(5, 5, 20), 0, 1, 1), h.now());
  EXPECT_EQ(in.counts().forgotten, 1u);
  EXPECT_EQ(in.counts().refused, 2u);
  // Another origin with the same session number is another stream.
  Setpoint other = stream_setpoint(0, 33'333'333, P(5, 5, 20), 0, 1, 9);
  other.origin.guid[0] = 7;
  in.on_setpoint(other, h.now());
  EXPECT_EQ(in.counts().first_points, GuardedInbox::kSlots + 3);
}

TEST(GuardedInbox, LinkQualityReachesTheCore) {
  // Auto latency: the core chooses from the link's measure, which must pass
  // through the guard (as in the PlayoutChoice tests).
  CoreConfig cfg;
  cfg.playout_latency_s = -1.0;
  const MachineProfile p = sherline();
  Harness h(p, cfg);
  const MachinePoint home = P(10.0, 10.0, 20.0);
  h.enable_and_home(home);
  AnalyticPartGuard guard(analytic_scene_info("bump-ball", p));
  GuardedInbox in(h.core(), guard, p);
  LinkQuality q;
  q.heartbeats = 100;
  q.delay_spread_ns = 2'000'000'000;
  in.on_link_quality(q);
  const std::int64_t per = seconds_to_nanos(p.update_period_s()).count();
  in.on_setpoint(stream_setpoint(0, per, home), h.now());
  h.tick();
  ASSERT_EQ(h.core().state(), MachineState::running);
  EXPECT_GT(h.core().status().playout_latency_s, 2.0) << "the link's 2 s spread was taken";
}

// ---------------------------------------------------------------- the replay

struct ReplayResult {
  MachineStatus status;
  MonitorCounts monitor;
  GuardCounts guard;
};

// The stream, written as CSV and read back, replayed in lock-step through
// the guard (or straight into the core) with the path monitor watching.
ReplayResult replay_descent(bool guarded) {
  const MachineProfile p = sherline();
  const auto stream = descent_into_bump(p, 1.0, 0.6, 3.0, 6.0);
  const auto csv = parse_setpoint_csv(format_setpoint_csv(stream), "descent.csv", 1);
  Harness h(p);
  h.enable_and_home(csv.front().sp.p_M);
  const AnalyticSceneInfo bump = analytic_scene_info("bump-ball", p);
  AnalyticPartGuard guard(bump);
  GuardedInbox in(h.core(), guard, p);
  MachineInbox& feed = guarded ? static_cast<MachineInbox&>(in) : h.inbox();
  PathMonitor monitor(p, p.update_period_s(), make_analytic_scene(bump));
  const MonoTime start = h.now();
  std::size_t i = 0;
  const MonoTime end = start + seconds_to_nanos(csv.back().rx_s + 3.0);
  while (h.now() < end) {
    while (i < csv.size() && start + seconds_to_nanos(csv[i].rx_s) <= h.now()) {
      feed.on_setpoint(csv[i].sp, start + seconds_to_nanos(csv[i].rx_s));
      ++i;
    }
    h.tick();
    monitor.observe(h.core());
  }
  return {h.core().status(), monitor.counts(), in.counts()};
}

TEST(GuardReplay, DescentIntoTheBumpHoldsOutsideThePart) {
  const ReplayResult r = replay_descent(true);
  EXPECT_EQ(r.status.state, MachineState::hold);
  EXPECT_EQ(r.status.reason, Reason::inside_stencil);
  EXPECT_GE(r.status.counters.rejected[static_cast<std::size_t>(Reason::inside_stencil)], 1u);
  EXPECT_EQ(r.monitor.stencil_violations, 0u);
  EXPECT_EQ(r.monitor.limit_violations, 0u);
  EXPECT_EQ(r.status.counters.steps_lost, 0u);
  EXPECT_GT(r.status.counters.executed, 30u) << "it did run until it had to stop";
  // After the first refusal every later setpoint is judged from the last
  // point passed, so none of them plays either.
  EXPECT_GE(r.guard.refused, 1u);
  EXPECT_EQ(r.guard.passed + r.guard.refused, r.guard.checked);
  EXPECT_LE(r.status.counters.executed, r.guard.passed) << "the hold drops what was not played yet";
}

TEST(GuardReplay, WithoutTheGuardTheSameStreamEntersThePart) {
  const ReplayResult r = replay_descent(false);
  EXPECT_GT(r.monitor.stencil_violations, 1000u);
  EXPECT_EQ(r.status.counters.rejected[static_cast<std::size_t>(Reason::inside_stencil)], 0u);
}

}  // namespace
}  // namespace telemill::machine_site::test
