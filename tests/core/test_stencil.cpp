// The analytic stencils against the independent oracle: point and swept
// collision, the nearest free point (sliding) against brute force, the
// crease, the thin wall, and the thesis's approximate flat-end-mill variant.

#include <gtest/gtest.h>

#include <random>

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

class CoreStencilCase : public ::testing::TestWithParam<Case> {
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

TEST_P(CoreStencilCase, PointCollisionMatchesOracle) {
  std::mt19937_64 rng(101);
  int inside = 0;
  for (int i = 0; i < 200000; ++i) {
    const Eigen::Vector3d p = near_obstacle(info, profile, rng, spread_of(info));
    const double c = clearance(info, p);
    if (std::abs(c) < kTol) continue;
    ASSERT_EQ(stencil->collides(MachinePoint(p)), c < 0) << p.transpose() << " clearance " << c;
    inside += c < 0;
  }
  EXPECT_GT(inside, 1000);
}

TEST_P(CoreStencilCase, SweepCollisionMatchesOracle) {
  std::mt19937_64 rng(202);
  std::normal_distribution<double> n(0.0, 1.0);
  int hits = 0;
  for (int i = 0; i < 30000; ++i) {
    const Eigen::Vector3d a = near_obstacle(info, profile, rng, spread_of(info) * 1.5);
    const double len = (i % 3 == 0) ? 0.05 : (i % 3 == 1) ? 0.6 : 5.0;
    const Eigen::Vector3d b = a + len * testing::draw3(n, rng).normalized();
    const double c = sweep_clearance(info, a, b, 64);
    if (std::abs(c) < 1e-7) continue;
    ASSERT_EQ(stencil->sweep_collides(MachinePoint(a), MachinePoint(b)), c < 0)
        << a.transpose() << " -> " << b.transpose() << " clearance " << c;
    hits += c < 0;
  }
  EXPECT_GT(hits, 100);
}

TEST_P(CoreStencilCase, NearestFreeOfFreeVisibleTargetIsTarget) {
  std::mt19937_64 rng(505);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d t = near_obstacle(info, profile, rng, spread_of(info) * 1.5);
    if (clearance(info, t) < kTol) continue;
    const Eigen::Vector3d from = t + Eigen::Vector3d(0.01, -0.01, 0.005);
    if (sweep_clearance(info, from, t) < kTol) continue;
    MachinePoint out;
    ASSERT_EQ(stencil->nearest_free(MachinePoint(from), MachinePoint(t), out), Status::ok);
    EXPECT_EQ(out.v, t);
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, CoreStencilCase, ::testing::ValuesIn(all_cases()),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           std::string n = i.param.profile + "_" + i.param.scene;
                           for (auto& ch : n) {
                             if (ch == '-') ch = '_';
                           }
                           return n;
                         });

TEST(CoreStencil, CreaseWhereBumpMeetsPlane) {
  const MachineProfile p = machine_profile_by_name("sherline-2001");
  for (const char* scene : {"bump-ball", "bump-flat"}) {
    const AnalyticSceneInfo s = analytic_scene_info(scene, p);
    const AnalyticStencil st(s);
    const Eigen::Vector3d c = s.sphere_centre_M.v;
    const double ring = s.sphere_radius_mm + s.tool.radius_mm;  // the body meets the sphere below its equator
    // Below the plane, just inside the ring: the nearest free point is on the
    // crease, at the plane and on the ring.
    const Eigen::Vector3d t(c.x() + ring - 0.3, c.y(), s.plane_z_mm - 0.2);
    const Eigen::Vector3d q = st.project_free(t);
    EXPECT_NEAR(q.z(), s.plane_z_mm, 1e-9) << scene;
    EXPECT_NEAR(std::hypot(q.x() - c.x(), q.y() - c.y()), ring, 1e-6) << scene;
    EXPECT_NEAR((q - t).norm(), std::hypot(0.3, 0.2), 1e-6) << scene;
    EXPECT_GE(clearance(s, q), -kTol);
  }
}

TEST(CoreStencil, ThinWallIsNotSnappedThrough) {
  for (const char* prof : {"sherline-2001", "hobby-router"}) {
    const MachineProfile p = machine_profile_by_name(prof);
    const AnalyticSceneInfo s = analytic_scene_info("thin-wall", p);
    const AnalyticStencil st(s);
    const double xm = 0.5 * (s.wall_min_M.x() + s.wall_max_M.x());
    const double ym = 0.5 * (s.wall_min_M.y() + s.wall_max_M.y());
    const double z = s.plane_z_mm + 1.0;
    // From the -x side to a free point just beyond the wall.
    const Eigen::Vector3d from(s.wall_min_M.x() - s.tool.radius_mm - 0.05, ym, z);
    const Eigen::Vector3d target(s.wall_max_M.x() + s.tool.radius_mm + 0.1, ym + 0.05, z);
    ASSERT_GE(clearance(s, target), 0.0);
    MachinePoint out;
    ASSERT_EQ(st.nearest_free(MachinePoint(from), MachinePoint(target), out), Status::ok);
    EXPECT_LT(out.x(), xm) << prof;
    EXPECT_GE(sweep_clearance(s, from, out.v, 64), -kTol);
    // Sliding: it ends on the near face, as close to the target as that face allows.
    EXPECT_NEAR(out.x(), s.wall_min_M.x() - s.tool.radius_mm, 1e-6);
    EXPECT_NEAR(out.y(), target.y(), 1e-6);
  }
}

// Appendix B.2's approximate flat-end-mill model against the exact one.
TEST(CoreStencil, ThesisFlatApproximationDiffersFromExact) {
  const MachineProfile p = machine_profile_by_name("sherline-2001");
  const AnalyticSceneInfo s = analytic_scene_info("bump-flat", p);
  const AnalyticStencil exact(s, FlatBumpModel::exact);
  const AnalyticStencil approx(s, FlatBumpModel::thesis_approx);
  const Eigen::Vector3d c = s.sphere_centre_M.v;
  const double R = s.sphere_radius_mm;
  const double r = s.tool.radius_mm;
  // Query from far out along the ray from the sphere centre through the
  // target: a clear line of sight to either model's answer.
  auto query = [&](const AnalyticStencil& st, const Eigen::Vector3d& t, MachinePoint& out_q) {
    Eigen::Vector3d from = c + (t - c).normalized() * (R + r + 5.0);
    if (from.z() < t.z()) from.z() = t.z();  // never from below the plane
    return st.nearest_free(MachinePoint(from), MachinePoint(t), out_q);
  };
  MachinePoint qa, qe;

  // 1. Above the equator, off the peak: the thesis moves horizontally onto
  //    the slice, which is farther than the exact nearest point (normal to
  //    the torus-like surface).
  const Eigen::Vector3d t1(c.x() + r + 0.7 * R * std::cos(0.8), c.y(), c.z() + 0.7 * R * std::sin(0.8) - 0.2);
  ASSERT_EQ(query(approx, t1, qa), Status::ok);
  ASSERT_EQ(query(exact, t1, qe), Status::ok);
  EXPECT_NEAR(qa.z(), t1.z(), 1e-12);  // horizontal correction
  EXPECT_GT((qa.v - t1).norm(), (qe.v - t1).norm() + 1e-3);

  // 2. The peak special case is a jump: just inside and just outside the
  //    tool radius from the axis the thesis answers differ by millimetres,
  //    the exact answers by almost nothing.
  const double zt = c.z() + R - 0.5;
  const Eigen::Vector3d in(c.x() + r - 1e-4, c.y(), zt), out(c.x() + r + 1e-4, c.y(), zt);
  MachinePoint a_in, a_out, e_in, e_out;
  ASSERT_EQ(query(approx, in, a_in), Status::ok);
  ASSERT_EQ(query(approx, out, a_out), Status::ok);
  ASSERT_EQ(query(exact, in, e_in), Status::ok);
  ASSERT_EQ(query(exact, out, e_out), Status::ok);
  EXPECT_GT((a_in.v - a_out.v).norm(), 0.3);
  EXPECT_LT((e_in.v - e_out.v).norm(), 1e-2);

  // 3. Below the equator the thesis ignores the tool body: its answer
  //    leaves the body inside the sphere, which the exact model (and the
  //    oracle) call a collision.
  const Eigen::Vector3d t3(c.x() + R * 0.9, c.y(), c.z() - 0.5 * R);
  ASSERT_EQ(query(approx, t3, qa), Status::ok);
  EXPECT_FALSE(approx.collides(qa));
  EXPECT_TRUE(exact.collides(qa));
  EXPECT_LT(clearance(s, qa.v), -0.1);
  ASSERT_EQ(query(exact, t3, qe), Status::ok);
  EXPECT_GE(clearance(s, qe.v), -kTol);
}

TEST(CoreStencil, UnknownSceneListsKnownOnes) {
  const MachineProfile p = machine_profile_by_name("sherline-2001");
  try {
    analytic_scene_info("moon", p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("moon"), std::string::npos);
    EXPECT_NE(m.find("thin-wall"), std::string::npos);
  }
  AnalyticSceneInfo bad = analytic_scene_info("bump-ball", p);
  bad.sphere_radius_mm = -1.0;
  EXPECT_THROW(make_analytic_scene(bad), std::invalid_argument);
  bad = analytic_scene_info("thin-wall", p);
  bad.tool.kind = ToolKind::flat;
  EXPECT_THROW(make_analytic_scene(bad), std::invalid_argument);
}

TEST(CoreStencil, ScenesArePlacedInTheEnvelope) {
  for (const char* prof : {"sherline-2001", "hobby-router"}) {
    const MachineProfile p = machine_profile_by_name(prof);
    for (const auto& name : analytic_scene_names()) {
      const AnalyticSceneInfo s = analytic_scene_info(name, p);
      EXPECT_GT(s.plane_z_mm, p.envelope_min_M().z());
      if (s.has_sphere) {
        EXPECT_NEAR(s.sphere_centre_M.z() - s.sphere_radius_mm, s.plane_z_mm, 1e-12);  // rests on the plane
        EXPECT_LT(s.sphere_centre_M.z() + s.sphere_radius_mm, p.envelope_max_M().z());
      }
      if (s.has_wall) {
        EXPECT_NEAR(s.wall_max_M.x() - s.wall_min_M.x(), 0.2, 1e-12);
        EXPECT_NEAR(s.wall_min_M.z(), s.plane_z_mm, 1e-12);
      }
      EXPECT_FALSE(make_analytic_scene(s)->describe().empty());
    }
  }
}

}  // namespace
}  // namespace telemill
