// Closed-loop runs of the simulated operator through every scripted task on
// both reference machines (each with a device whose workspace fits its
// scaled envelope), in lock-step.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "closed_loop_checks.hpp"

namespace telemill::test {
namespace {

struct Case {
  std::string machine, device, task;
};

std::string case_name(const testing::TestParamInfo<Case>& i) {
  std::string s = i.param.machine + "_" + i.param.task;
  for (char& c : s) {
    if (c == '-') c = '_';
  }
  return s;
}

class ClosedLoop : public testing::TestWithParam<Case> {};

TEST_P(ClosedLoop, SafeStableAndWithinLimits) {
  const Case& c = GetParam();
  RunSpec spec;
  spec.machine = c.machine;
  spec.device = c.device;
  spec.task = c.task;
  spec.seed = 7;
  ContractObserver obs;
  auto run = make_run(spec, &obs);
  obs.bind(run->machine, *run->stencil);
  ASSERT_NE(run->sim, nullptr);
  EXPECT_TRUE(run->path_fits_workspace) << "task path leaves the device workspace";
  EnergyProbe energy;
  energy.attach(*run);
  run->run();

  const auto& hs = run->app->haptic_loop().stats();
  const auto& as = run->app->analysis_loop().stats();
  // The virtual tool never enters the stencil, leaves the envelope, or
  // breaks the per-axis speed and acceleration bounds.
  EXPECT_EQ(obs.violations(), 0u) << obs.violation();
  ASSERT_GT(obs.setpoints().size(), 100u);
  EXPECT_EQ(as.setpoints_sent, as.steps) << "every analysis period sends a setpoint";
  EXPECT_EQ(run->mill->speed_violations(), 0u);
  // The force never exceeds the device's limit.
  EXPECT_LE(hs.max_force_n, run->device.max_force_n + 1e-12);
  EXPECT_GT(hs.max_force_n, 0.1) << "the operator felt nothing: the loop is not closed";
  // Stable: the device never holds more energy than the hand and the tool put in.
  EXPECT_GT(energy.samples(), 1000u);
  EXPECT_LE(energy.max_excess_j(), 1e-4) << "max energy " << energy.max_energy_j() << " J";
  std::printf("[ energy ] %s/%s: max E %.4g J, max excess over input %.3g J, hand work %.4g J\n", c.machine.c_str(),
              c.task.c_str(), energy.max_energy_j(), energy.max_excess_j(), energy.hand_work_j());
  std::string why;
  EXPECT_TRUE(run->app->summary_ok(&why)) << why;
  EXPECT_EQ(hs.fault_steps, 0u);

  // Task-specific evidence that the task did what it is for.
  const auto& sps = obs.setpoints();
  const MachinePoint& last = sps.back().p_M;
  if (c.task == "trace-bump") {
    // The tool went over the bump: it reached the top and the far side.
    double z_max = -1e9;
    for (const auto& sp : sps) z_max = std::max(z_max, sp.p_M.z());
    const double top = run->scene.sphere_centre_M.z() + run->scene.sphere_radius_mm;
    EXPECT_GT(z_max, top - 0.1);
    EXPECT_GT(last.x(), run->scene.sphere_centre_M.x() + run->scene.sphere_radius_mm);
    EXPECT_GT(as.flag_counts[2], 10u) << "no contact recorded";
  } else if (c.task == "hard-push") {
    EXPECT_GT(hs.saturated_steps, 500u) << "the push did not saturate the force";
    double z_min = 1e9;
    for (const auto& sp : sps) z_min = std::min(z_min, sp.p_M.z());
    EXPECT_GE(z_min, run->scene.plane_z_mm - 1e-9);
    EXPECT_LT(z_min, run->scene.plane_z_mm + 0.05) << "the tool never reached the plane";
  } else if (c.task == "rapid") {
    EXPECT_GT(as.flag_counts[0], 50u) << "rapid moves were not speed limited";
  } else if (c.task == "thin-wall") {
    // Pushed far through, the tool stays on its own side of the wall.
    const double start_x = run->task.start_M.x();
    const double wall_mid = 0.5 * (run->scene.wall_min_M.x() + run->scene.wall_max_M.x());
    for (const auto& sp : sps) ASSERT_EQ(sp.p_M.x() < wall_mid, start_x < wall_mid);
    double closest = 1e9;
    for (const auto& sp : sps) closest = std::min(closest, std::abs(sp.p_M.x() - wall_mid));
    EXPECT_LT(closest, 0.5 * (run->scene.wall_max_M.x() - run->scene.wall_min_M.x()) + run->scene.tool.radius_mm + 0.05)
        << "the tool never reached the wall";
    EXPECT_GT(hs.saturated_steps, 100u);
  } else if (c.task == "raster") {
    double y_lo = 1e9, y_hi = -1e9;
    for (const auto& sp : sps) {
      y_lo = std::min(y_lo, sp.p_M.y());
      y_hi = std::max(y_hi, sp.p_M.y());
    }
    EXPECT_GT(y_hi - y_lo, run->scene.sphere_radius_mm) << "the raster did not sweep";
  }
}

std::vector<Case> cases() {
  std::vector<Case> v;
  const std::pair<const char*, const char*> rigs[] = {{"sherline-2001", "suzuki-2001"},
                                                      {"hobby-router", "phantom-desktop"}};
  for (const auto& [m, d] : rigs) {
    for (const char* t : {"trace-bump", "raster", "hard-push", "rapid", "thin-wall", "random", "plane-scan"}) {
      v.push_back({m, d, t});
    }
  }
  return v;
}

INSTANTIATE_TEST_SUITE_P(AllTasks, ClosedLoop, testing::ValuesIn(cases()), case_name);

// The stability measure can fail: a 100 Hz haptic loop with no damping
// anywhere (no coupling damping, no hand damping, no device friction) pumps
// energy through the sampled spring, and the probe sees it.
TEST(StabilityMeasure, DetectsSampledSpringInstability) {
  RunSpec spec;
  spec.task = "hard-push";
  spec.haptic_rate_hz = 100.0;
  spec.analysis_rate_hz = 30.0;
  spec.damping_n_s_per_m = 0.0;
  spec.hand.damping_n_s_per_m = 0.0;
  spec.dynamics.coulomb_friction_n = 0.0;
  spec.dynamics.viscous_n_s_per_m = 0.0;
  spec.duration_s = 8.0;
  auto run = make_run(spec);
  EnergyProbe energy;
  energy.attach(*run);
  run->run();
  EXPECT_GT(energy.max_excess_j(), 1e-3);
  std::printf("[ energy ] undamped 100 Hz loop: max excess over input %.3g J\n", energy.max_excess_j());
}

}  // namespace
}  // namespace telemill::test
