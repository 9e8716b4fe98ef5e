// Every scripted task on a mesh part, in lock-step: the shipped die-block
// scene (part and clamps) and the same part as a bare STL. The tasks are
// laid out by probing the mesh stencil; the virtual tool must never enter the
// part or leave the envelope, the force stays within the device's limit, and
// the tool really meets the part.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "closed_loop_checks.hpp"

namespace telemill::test {
namespace {

struct MeshCase {
  std::string scene_file;  // relative to the config directory
  std::string task;
};

std::string mesh_case_name(const testing::TestParamInfo<MeshCase>& i) {
  std::string s = std::filesystem::path(i.param.scene_file).extension().string().substr(1) + "_" + i.param.task;
  for (char& c : s) {
    if (c == '-') c = '_';
  }
  return s;
}

class MeshTasks : public testing::TestWithParam<MeshCase> {};

TEST_P(MeshTasks, SafeAndTouchingThePart) {
  const MeshCase& c = GetParam();
  RunSpec spec;
  spec.machine = "sherline-2001";
  spec.device = "suzuki-2001";
  spec.task = c.task;
  spec.scene = (std::filesystem::path(TELEMILL_CONFIG_DIR) / c.scene_file).string();
  spec.seed = 11;
  ContractObserver obs;
  auto run = make_run(spec, &obs);
  obs.bind(run->machine, *run->stencil);
  ASSERT_TRUE(run->task_scene.has_part);
  run->run();

  const auto& hs = run->app->haptic_loop().stats();
  const auto& as = run->app->analysis_loop().stats();
  EXPECT_EQ(obs.violations(), 0u) << obs.violation();
  ASSERT_GT(obs.setpoints().size(), 100u);
  EXPECT_EQ(as.setpoints_sent, as.steps);
  EXPECT_EQ(run->mill->speed_violations(), 0u);
  EXPECT_LE(hs.max_force_n, run->device.max_force_n + 1e-12);
  std::string why;
  EXPECT_TRUE(run->app->summary_ok(&why)) << why;
  EXPECT_EQ(hs.fault_steps, 0u);
  // The part stopped the tool somewhere (flag_counts[2]: kCollision, bit 2);
  // hard-push presses on the plane beside the part by design (with the
  // scene's clamps it lands on a clamp).
  if (c.task != "hard-push") {
    EXPECT_GT(as.flag_counts[2], 0u) << "never met the part";
  }
  std::printf("[ mesh ] %s %s: %llu setpoints, %llu collision steps, max force %.2f N\n", c.scene_file.c_str(),
              c.task.c_str(), static_cast<unsigned long long>(obs.setpoints().size()),
              static_cast<unsigned long long>(as.flag_counts[2]), hs.max_force_n);
}

std::vector<MeshCase> mesh_cases() {
  std::vector<MeshCase> v;
  for (const char* f : {"scenes/die-block.toml", "parts/die-block.stl"}) {
    for (const std::string& t : task_names()) v.push_back({f, t});
  }
  return v;
}

INSTANTIATE_TEST_SUITE_P(DieBlock, MeshTasks, testing::ValuesIn(mesh_cases()), mesh_case_name);

}  // namespace
}  // namespace telemill::test
