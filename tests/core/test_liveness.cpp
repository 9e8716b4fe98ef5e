// The analysis step on the analytic scenes keeps following a wandering hand:
// the same liveness check the mesh analysis runs make (tests/support/
// wander.hpp), on every scene and profile. The sticking contact model,
// which holds the tool where it touched, shows that the check sees a stall.
#include <gtest/gtest.h>

#include <string>

#include "telemill/core/analysis.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"
#include "wander.hpp"

using namespace telemill;
using telemill::testing::kMaxStallSteps;
using telemill::testing::Outcome;
using telemill::testing::run;
using telemill::testing::Wander;

TEST(AnalyticLiveness, TheToolKeepsFollowingTheHandOnEveryScene) {
  for (const char* profile_name : {"sherline-2001", "hobby-router"}) {
    const MachineProfile prof = machine_profile_by_name(profile_name);
    for (const std::string& scene : analytic_scene_names()) {
      const AnalyticSceneInfo info = analytic_scene_info(scene, prof);
      const auto stencil = make_analytic_scene(info);
      // Around the obstacle and down to below the tooling plane.
      Eigen::Vector3d lo, hi;
      if (info.has_sphere) {
        const Eigen::Vector3d c = info.sphere_centre_M.v;
        const double R = info.sphere_radius_mm + 4.0;
        lo = Eigen::Vector3d(c.x() - R, c.y() - R, info.plane_z_mm - 1.0);
        hi = Eigen::Vector3d(c.x() + R, c.y() + R, c.z() + R);
      } else if (info.has_wall) {
        lo = info.wall_min_M.v - Eigen::Vector3d(6.0, -1.0, 0.0);
        hi = info.wall_max_M.v + Eigen::Vector3d(6.0, -1.0, 2.0);
        lo.z() = info.plane_z_mm - 1.0;
      } else {
        const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
        lo = Eigen::Vector3d(mid.x() - 15.0, mid.y() - 15.0, info.plane_z_mm - 2.0);
        hi = Eigen::Vector3d(mid.x() + 15.0, mid.y() + 15.0, info.plane_z_mm + 4.0);
      }
      lo = lo.cwiseMax(prof.envelope_min_M().v);
      hi = hi.cwiseMin(prof.envelope_max_M().v);
      const MachinePoint start(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), hi.z());
      ASSERT_FALSE(stencil->collides(start)) << scene;
      for (const ContactModel contact : {ContactModel::sliding, ContactModel::sticking}) {
        const VirtualToolModel model(prof, stencil, contact);
        const Wander w(7, lo, hi, 0.5);
        const Outcome o = run(model, start, w, 3000);
        const std::string what =
            std::string(profile_name) + " " + scene + (contact == ContactModel::sliding ? " sliding" : " sticking");
        ASSERT_EQ(o.path.size(), 3001u) << what;
        EXPECT_GT(o.collisions, 100) << what << ": the hand must press on the obstacle";
        if (contact == ContactModel::sliding) {
          EXPECT_LE(o.longest_stall, kMaxStallSteps) << what << ": stuck until step " << o.longest_stall_end;
        } else {
          // Sticking holds the tool where it touched while the hand pulls
          // along the surface: the check must see that as standing still.
          EXPECT_GT(o.longest_stall, kMaxStallSteps) << what << ": the stall check saw no stall";
        }
      }
    }
  }
}
