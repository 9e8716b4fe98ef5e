// Playout and watchdog: constant latency on the machine clock, late bursts
// never executed faster than planned, a stream that stops mid-move ends in
// the operator station's discrete braking (within a_max) reported as HOLD,
// and a stream that comes back with a jump is refused.

#include "support.hpp"
#include "telemill/core/speed_limit.hpp"

namespace telemill::machine_site::test {
namespace {

const MachinePoint kHome(10.0, 10.0, 10.0);

// A diagonal move at full speed: x and y at v_max, z at half of it.
std::vector<Setpoint> cruise(std::uint64_t session, MachinePoint p, int n, std::int64_t src0 = 0) {
  std::vector<Setpoint> out;
  const std::int64_t per = seconds_to_nanos(1.0 / 30.0).count();
  const double a = 14.0 / 900.0;
  const double vmax = 1.4 / 30.0;
  double v = 0.0;
  for (int k = 0; k < n; ++k) {
    Setpoint s;
    s.machine_id = 1;
    s.session_id = session;
    s.sequence = static_cast<std::uint64_t>(k + 1);
    s.period_ns = per;
    s.source_time_ns = src0 + k * per;
    s.p_M = p;
    out.push_back(s);
    v = std::min(v + a, vmax);
    p = p + MachineVec(v, v, 0.5 * v);
  }
  return out;
}

std::vector<Delivery> on_time(const std::vector<Setpoint>& sps, MonoTime t0) {
  std::vector<Delivery> d;
  for (const Setpoint& s : sps) d.push_back({s, t0 + Nanos{s.source_time_ns - sps.front().source_time_ns}});
  return d;
}

TEST(Watchdog, StreamStopsMidMoveStopsWithinAccelAndHolds) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  const auto sps = cruise(1, kHome, 60);  // 2 s, at full speed after 0.1 s
  const MonoTime t0 = h.now();
  std::vector<MachineVec> v;
  std::vector<std::uint64_t> executed;
  h.play(on_time(sps, t0), t0 + seconds_to_nanos(4.0), [&](MonoTime) {
    v.push_back(h.core().commanded_v_M());
    executed.push_back(h.counters().executed);
  });
  EXPECT_EQ(h.core().state(), MachineState::hold);
  EXPECT_EQ(h.core().status().reason, Reason::stream_starved);
  EXPECT_EQ(h.counters().holds, 1u);
  EXPECT_EQ(h.counters().executed, sps.size());
  EXPECT_EQ(h.core().commanded_v_M().norm(), 0.0);
  // After the last setpoint: the station's discrete braking, one brake step
  // per stream period T, so the velocity changes by at most a_max T per axis
  // at a knot, and no axis reverses (the direction is kept).
  const std::int64_t per_ns = sps[1].period_ns;
  const double per_s = static_cast<double>(per_ns) / 1e9;
  bool decelerated = false;
  for (std::size_t k = 1; k < v.size(); ++k) {
    if (executed[k - 1] < sps.size()) continue;
    for (int i = 0; i < 3; ++i) {
      const double dv = v[k][i] - v[k - 1][i];
      EXPECT_LE(std::fabs(dv), 14.0 * per_s * (1 + 1e-9) + 1e-12) << "axis " << i << " tick " << k;
      EXPECT_GE(v[k][i] * v[k - 1][i], -1e-12) << "reversal on axis " << i;
    }
    if (v[k].norm() < v[k - 1].norm()) decelerated = true;
  }
  EXPECT_TRUE(decelerated);
  // Stopped where repeated brake_step from the last step stops, on the same
  // line: short of the continuous v^2 / (2 a) by up to about v T / 2.
  const StepLimits lim = make_step_limits(h.profile().max_speed_mm_s(), h.profile().max_accel_mm_s2(), per_s);
  Eigen::Vector3d stop = sps.back().p_M.v;
  int brake_steps = 0;
  for (Eigen::Vector3d s = brake_step(sps.back().p_M.v - sps[sps.size() - 2].p_M.v, lim.max_dstep_mm);
       s != Eigen::Vector3d::Zero(); s = brake_step(s, lim.max_dstep_mm)) {
    stop += s;
    ++brake_steps;
  }
  EXPECT_GT(brake_steps, 1);
  EXPECT_LE((h.core().commanded_p_M().v - stop).norm(), 1e-9);
  const MachineVec over = h.core().commanded_p_M() - sps.back().p_M;
  const double vx = 1.4;
  EXPECT_LE(over.x(), vx * vx / (2 * 14.0) + 1e-9);
  EXPECT_GE(over.x(), vx * vx / (2 * 14.0) - vx * per_s / 2 - 1e-6);
  EXPECT_NEAR(over.y(), over.x(), 1e-9);
  EXPECT_NEAR(over.z(), 0.5 * over.x(), 1e-9);
  // The table stops too, with nothing lost.
  h.run_for(0.3);
  EXPECT_EQ(h.counters().steps_lost, 0u);
  EXPECT_NEAR(h.core().status().table_p_M.x(), h.core().commanded_p_M().x(), 2.0 / 630.0);
}

TEST(Watchdog, ResumeWithAJumpIsRefusedAtThePositionAccepted) {
  Harness h(sherline());
  h.enable_and_home(kHome);
  const auto sps = cruise(1, kHome, 40);
  const MonoTime t0 = h.now();
  // The link drops after 20 setpoints; the station goes on planning.
  std::vector<Delivery> d = on_time(sps, t0);
  d.resize(20);
  h.play(d, t0 + seconds_to_nanos(2.0));
  ASSERT_EQ(h.core().state(), MachineState::hold);
  // The old session comes back where its virtual tool is now: refused.
  h.inbox().on_setpoint(sps[35], h.now());
  h.tick();
  EXPECT_EQ(h.rejected(Reason::wrong_session), 1u);
  // A new session from the station's virtual tool, not where the machine stopped.
  const auto jump = cruise(2, sps[35].p_M, 5, 10'000'000'000);
  h.inbox().on_setpoint(jump[0], h.now());
  h.tick();
  EXPECT_EQ(h.rejected(Reason::jump_at_stream_start), 1u);
  EXPECT_EQ(h.core().state(), MachineState::hold);
  // Re-anchored to the reported position: accepted.
  const auto again = cruise(3, h.core().status().motor_p_M, 5, 20'000'000'000);
  h.inbox().on_setpoint(again[0], h.now());
  h.tick();
  EXPECT_EQ(h.core().state(), MachineState::running);
}

TEST(Watchdog, LatencyIsConstantFromTheFirstArrival) {
  CoreConfig cfg;
  cfg.playout_latency_s = 0.25;
  Harness h(sherline(), cfg);
  h.enable_and_home(kHome);
  const auto sps = cruise(1, kHome, 30);
  // A link delay of 3 s (no clock sync: source times are another epoch).
  const MonoTime t0 = h.now() + seconds_to_nanos(3.0);
  std::vector<MonoTime> exec_at;
  std::uint64_t executed = 0;
  h.play(on_time(sps, t0), t0 + seconds_to_nanos(2.0), [&](MonoTime t) {
    if (h.counters().executed > executed) {
      executed = h.counters().executed;
      exec_at.push_back(t);
    }
  });
  ASSERT_EQ(exec_at.size(), sps.size());
  EXPECT_DOUBLE_EQ(h.core().status().playout_latency_s, 0.25);
  // Setpoint k is reached at t0 + L + k T (the tick that evaluates that time).
  for (std::size_t k = 0; k < exec_at.size(); ++k) {
    const double due = to_seconds(t0 - MonoTime{0}) + 0.25 + static_cast<double>(k) / 30.0;
    EXPECT_NEAR(to_seconds(exec_at[k] - MonoTime{0}), due - 1e-3, 1.01e-3) << k;
  }
}

TEST(Watchdog, LateBurstIsNeverPlayedFasterThanPlanned) {
  CoreConfig cfg;
  cfg.playout_latency_s = 0.5;
  Harness h(sherline(), cfg);
  h.enable_and_home(kHome);
  const auto sps = cruise(1, kHome, 30);
  const MonoTime t0 = h.now();
  std::vector<Delivery> d = on_time(sps, t0);
  // Setpoints 5..14 are held up by the link and arrive together.
  for (std::size_t k = 5; k < 15; ++k) d[k].rx = d[14].rx;
  std::vector<MachineVec> v;
  h.play(d, t0 + seconds_to_nanos(2.0), [&](MonoTime) { v.push_back(h.core().commanded_v_M()); });
  EXPECT_EQ(h.counters().rejected_total, 0u);
  EXPECT_EQ(h.counters().executed, sps.size());
  for (const MachineVec& vk : v) {
    EXPECT_LE(std::fabs(vk.x()), 1.4 * (1 + 1e-7));
    EXPECT_LE(std::fabs(vk.y()), 1.4 * (1 + 1e-7));
  }
}

TEST(Watchdog, AutoLatencyCoversTheLastStreamsLateness) {
  CoreConfig cfg;
  cfg.playout_latency_s = -1.0;
  Harness h(sherline(), cfg);
  h.enable_and_home(kHome);
  auto sps = cruise(1, kHome, 20);
  MonoTime t0 = h.now();
  std::vector<Delivery> d = on_time(sps, t0);
  d[10].rx = d[10].rx + seconds_to_nanos(0.1);  // one setpoint 100 ms late
  for (std::size_t k = 11; k < d.size(); ++k) d[k].rx = std::max(d[k].rx, d[10].rx);
  h.play(d, t0 + seconds_to_nanos(2.0));
  EXPECT_DOUBLE_EQ(h.core().status().playout_latency_s, 0.3) << "first stream: the default";
  ASSERT_EQ(h.core().state(), MachineState::hold);
  sps = cruise(2, h.core().status().motor_p_M, 20, 50'000'000'000);
  t0 = h.now();
  h.play(on_time(sps, t0), t0 + seconds_to_nanos(0.1));
  EXPECT_NEAR(h.core().status().playout_latency_s, 2.0 / 30.0 + 2.0 * 0.1, 1e-6);
}

}  // namespace
}  // namespace telemill::machine_site::test
