// Sliding remediation against brute force (label "slow": the brute force is
// deliberately naive and costly): the nearest free point found by the
// stencil must be within 1 µm of the nearest feasible point found by rays,
// bisection and local refinement on the independent oracle alone.

#include <gtest/gtest.h>

#include <random>

#include "brute_force.hpp"
#include "draw.hpp"
#include "oracle.hpp"
#include "telemill/core/analytic_stencil.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"

namespace telemill {
namespace {

using test::clearance;
using test::sweep_clearance;

constexpr double kTol = 1e-9;  // numerical tolerance of the oracle comparisons, mm

struct Case {
  std::string profile;
  std::string scene;
};

std::vector<Case> all_cases() {
  std::vector<Case> v;
  for (const char* p : {"sherline-2001", "hobby-router"}) {
    for (const auto& s : analytic_scene_names()) v.push_back({p, s});
  }
  return v;
}

// Random points concentrated around the obstacle (where it matters).
Eigen::Vector3d near_obstacle(const AnalyticSceneInfo& s, const MachineProfile& p, std::mt19937_64& rng,
                              double spread) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d c = 0.5 * (p.envelope_min_M().v + p.envelope_max_M().v);
  c.z() = s.plane_z_mm;
  if (s.has_sphere) c = s.sphere_centre_M.v;
  if (s.has_wall) c = 0.5 * (s.wall_min_M.v + s.wall_max_M.v);
  return c + spread * testing::draw3(n, rng);
}

double spread_of(const AnalyticSceneInfo& s) {
  if (s.has_sphere) return s.sphere_radius_mm + s.tool.radius_mm;
  if (s.has_wall) return 2.0;
  return 2.0;
}

class CoreSliding : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    profile = machine_profile_by_name(GetParam().profile);
    info = analytic_scene_info(GetParam().scene, profile);
    stencil = std::make_unique<AnalyticStencil>(info);
  }
  MachineProfile profile;
  AnalyticSceneInfo info;
  std::unique_ptr<AnalyticStencil> stencil;
};

// Sliding, unobstructed case: from a point well clear of the obstacle the
// nearest free point is reachable, and it must match brute force within
// 1 µm (and never be worse).
TEST_P(CoreSliding, NearestFreeMatchesBruteForce) {
  std::mt19937_64 rng(303);
  int checked = 0;
  for (int i = 0; i < 400 && checked < 40; ++i) {
    const Eigen::Vector3d t = near_obstacle(info, profile, rng, spread_of(info) * 0.8);
    if (clearance(info, t) >= 0) continue;  // only colliding targets are interesting
    const Eigen::Vector3d q = stencil->project_free(t);
    ASSERT_GE(clearance(info, q), -kTol) << t.transpose();
    const double dq = (q - t).norm();
    const auto bf = test::brute_nearest(
        t, dq * 1.5 + 0.05, [&](const Eigen::Vector3d& x) { return clearance(info, x) >= 0.0; }, 1000, 150,
        info.plane_z_mm);
    ASSERT_LE(dq, bf.distance + 1e-6) << "code " << q.transpose() << " brute " << bf.point.transpose();
    EXPECT_LE((q - bf.point).norm(), 1e-3)
        << "target " << t.transpose() << " code " << q.transpose() << " brute " << bf.point.transpose();
    // Through the interface: from straight above (free, clear line of
    // sight to the answer in these scenes) nearest_free gives the same.
    MachinePoint out;
    const Eigen::Vector3d from(q.x(), q.y(), profile.envelope_max_M().z());
    if (sweep_clearance(info, from, q, 64) > 1e-6) {
      ASSERT_EQ(stencil->nearest_free(MachinePoint(from), MachinePoint(t), out), Status::ok);
      EXPECT_LE((out.v - q).norm(), 1e-9);
    }
    ++checked;
  }
  if (info.has_sphere || info.has_wall || info.name == "plane") {
    EXPECT_GE(checked, 30);
  }
}

// Sliding in contact: the previous tool rests on the surface, the target is
// a short step into the obstacle. The answer must be free, reachable in a
// straight line, and as near as the nearest such point brute force finds.
TEST_P(CoreSliding, SlidingFromSurfaceMatchesBruteForce) {
  std::mt19937_64 rng(404);
  std::normal_distribution<double> n(0.0, 1.0);
  const double step = profile.axis[0].max_speed_mm_s / profile.update_rate_hz;
  int checked = 0;
  for (int i = 0; i < 400 && checked < 10; ++i) {
    const Eigen::Vector3d seed = near_obstacle(info, profile, rng, spread_of(info) * 0.8);
    if (clearance(info, seed) >= 0) continue;
    const Eigen::Vector3d from = stencil->project_free(seed);  // a point on the surface
    const Eigen::Vector3d t = from + step * testing::draw3(n, rng).normalized();
    if (clearance(info, t) >= 0) continue;
    MachinePoint out;
    ASSERT_EQ(stencil->nearest_free(MachinePoint(from), MachinePoint(t), out), Status::ok);
    const Eigen::Vector3d q = out.v;
    ASSERT_GE(clearance(info, q), -kTol);
    ASSERT_GE(sweep_clearance(info, from, q, 64), -kTol);
    const double dq = (q - t).norm();
    const auto bf = test::brute_nearest(
        t, dq * 1.5 + 0.01,
        [&](const Eigen::Vector3d& x) { return clearance(info, x) >= 0.0 && sweep_clearance(info, from, x, 8) >= 0.0; },
        300, 60, info.plane_z_mm);
    // The previous tool hovers kProjectionMargin_mm above the surface, so
    // what it can see is a cone a hair wider than the tangent half-space the
    // code slides in: the code may be farther by about
    // step * sqrt(2 margin / radius), far below a micrometre.
    EXPECT_LE(dq, bf.distance + 1e-4) << "from " << from.transpose() << " target " << t.transpose();
    EXPECT_LE((q - bf.point).norm(), 1e-3) << "from " << from.transpose() << " target " << t.transpose() << " code "
                                           << q.transpose() << " brute " << bf.point.transpose();
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

INSTANTIATE_TEST_SUITE_P(Scenes, CoreSliding, ::testing::ValuesIn(all_cases()),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           std::string n = i.param.profile + "_" + i.param.scene;
                           for (auto& ch : n) {
                             if (ch == '-') ch = '_';
                           }
                           return n;
                         });

}  // namespace
}  // namespace telemill
