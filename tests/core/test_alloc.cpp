// The analysis step and the coupling force run in loops: they must not
// allocate. This binary replaces the global allocation functions with
// counting ones and checks that the count does not move across the calls.

#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "draw.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/coupling.hpp"
#include "telemill/core/scenes.hpp"

namespace telemill {
namespace {

TEST(CoreAlloc, CounterWorks) {
  const std::uint64_t before = telemill::test::thread_allocations();
  auto* p = new int(3);
  EXPECT_EQ(telemill::test::thread_allocations(), before + 1);
  delete p;
}

TEST(CoreAlloc, AnalysisStepAllocatesNothing) {
  for (const char* prof : {"sherline-2001", "hobby-router"}) {
    const MachineProfile profile = machine_profile_by_name(prof);
    for (const auto& scene : analytic_scene_names()) {
      for (ContactModel cm : {ContactModel::sliding, ContactModel::sticking}) {
        const AnalyticSceneInfo info = analytic_scene_info(scene, profile);
        const VirtualToolModel model(profile, make_analytic_scene(info), cm);
        const Eigen::Vector3d lo = profile.envelope_min_M().v, hi = profile.envelope_max_M().v;
        VirtualTool vt;
        vt.p_M = MachinePoint(lo.x() + 1, lo.y() + 1, hi.z() - 1);
        std::mt19937_64 rng(1);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        // Targets prepared before counting: the loop itself must not allocate.
        std::vector<MachinePoint> targets;
        for (int k = 0; k < 3000; ++k) {
          targets.emplace_back(Eigen::Vector3d(lo + testing::draw3(u, rng).cwiseProduct(hi - lo)));
        }
        targets.emplace_back(std::nan(""), 0.0, 0.0);
        const double T = profile.update_period_s();
        int contacts = 0;
        const std::uint64_t before = telemill::test::thread_allocations();
        for (const auto& t : targets) {
          for (int r = 0; r < 5; ++r) {
            (void)model.step(t, T, vt);
            contacts += vt.has(kCollision) || vt.has(kBraking);
          }
        }
        (void)model.step(targets[0], -1.0, vt);
        EXPECT_EQ(telemill::test::thread_allocations(), before) << prof << " " << scene;
        if (scene != "plane") {
          EXPECT_GT(contacts, 0) << prof << " " << scene;
        }
      }
    }
  }
}

TEST(CoreAlloc, CouplingForceAllocatesNothing) {
  const CouplingGains g = make_coupling_gains(device_profile_by_name("falcon"));
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-40.0, 40.0);
  double sum = 0.0;
  const std::uint64_t before = telemill::test::thread_allocations();
  for (int k = 0; k < 100000; ++k) {
    CouplingOutput out;
    const HapticPoint grip(testing::draw3(u, rng));
    const HapticVec grip_v(u(rng), 0, 0);
    const HapticPoint tool(testing::draw3(u, rng));
    (void)coupling_force(g, grip, grip_v, tool, HapticVec(), out);
    sum += out.f_H.x();
  }
  EXPECT_EQ(telemill::test::thread_allocations(), before);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace telemill
