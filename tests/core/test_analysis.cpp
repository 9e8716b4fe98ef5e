// The analysis step: bad input leaves the tool where it was; free motion,
// contact, envelope and braking behave as documented; flags say which
// limiter acted.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "oracle.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/core/speed_limit.hpp"

namespace telemill {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

// Bit-for-bit equality (a NaN left in place compares equal to itself).
bool same_bits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0;
}
bool same(const VirtualTool& a, const VirtualTool& b) {
  return same_bits(a.p_M.v, b.p_M.v) && same_bits(a.step_M.v, b.step_M.v) && a.spindle_rpm == b.spindle_rpm &&
         a.spindle_on == b.spindle_on && a.coolant_on == b.coolant_on && a.flags == b.flags;
}

struct Rig {
  explicit Rig(const std::string& profile_name, const std::string& scene, ContactModel cm = ContactModel::sliding)
      : profile(machine_profile_by_name(profile_name)),
        info(analytic_scene_info(scene, profile)),
        model(profile, make_analytic_scene(info), cm) {}
  double T() const { return profile.update_period_s(); }
  VirtualTool at(const Eigen::Vector3d& p) const {
    VirtualTool vt;
    vt.p_M = MachinePoint(p);
    return vt;
  }
  MachineProfile profile;
  AnalyticSceneInfo info;
  VirtualToolModel model;
};

TEST(CoreAnalysis, BadInputLeavesToolUnchanged) {
  Rig rig("sherline-2001", "bump-ball");
  VirtualTool vt = rig.at({10, 10, 20});
  vt.step_M = MachineVec(0.01, 0, 0);
  vt.spindle_on = true;
  vt.spindle_rpm = 2000;
  vt.flags = kSpeedLimited;
  const VirtualTool before = vt;
  const MachinePoint good(12, 10, 20);
  EXPECT_EQ(rig.model.step(MachinePoint(kNaN, 1, 1), rig.T(), vt), Status::non_finite_input);
  EXPECT_EQ(rig.model.step(MachinePoint(1, kInf, 1), rig.T(), vt), Status::non_finite_input);
  EXPECT_EQ(rig.model.step(MachinePoint(1, 1, -kInf), rig.T(), vt), Status::non_finite_input);
  EXPECT_EQ(rig.model.step(good, 0.0, vt), Status::bad_period);
  EXPECT_EQ(rig.model.step(good, -0.01, vt), Status::bad_period);
  EXPECT_EQ(rig.model.step(good, kNaN, vt), Status::bad_period);
  EXPECT_EQ(rig.model.step(good, kInf, vt), Status::bad_period);
  EXPECT_TRUE(same(vt, before));
  // A corrupted state (non-finite, or a last step over the speed limit).
  VirtualTool bad = vt;
  bad.p_M = MachinePoint(kNaN, 0, 0);
  const VirtualTool bad_before = bad;
  EXPECT_EQ(rig.model.step(good, rig.T(), bad), Status::non_finite_input);
  EXPECT_TRUE(same(bad, bad_before));
  bad = vt;
  bad.step_M = MachineVec(1.0, 0, 0);
  EXPECT_EQ(rig.model.step(good, rig.T(), bad), Status::infeasible);
  EXPECT_EQ(bad.step_M.x(), 1.0);
  // A good step after all that works.
  EXPECT_EQ(rig.model.step(good, rig.T(), vt), Status::ok);
  EXPECT_NE(vt.p_M, before.p_M);
  EXPECT_TRUE(vt.spindle_on);
  EXPECT_EQ(vt.spindle_rpm, 2000);
}

TEST(CoreAnalysis, ConstructorValidates) {
  const MachineProfile p = machine_profile_by_name("sherline-2001");
  EXPECT_THROW(VirtualToolModel(p, nullptr, ContactModel::sliding), std::invalid_argument);
  MachineProfile bad = p;
  bad.axis[1].max_accel_mm_s2 = 0.0;
  try {
    VirtualToolModel m(bad, std::make_shared<EmptyStencil>(), ContactModel::sliding);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("axis.y.max_accel_mm_s2"), std::string::npos) << e.what();
  }
}

TEST(CoreAnalysis, FreeMotionReachesTargetWithinLimits) {
  for (const char* prof : {"sherline-2001", "hobby-router"}) {
    Rig rig(prof, "plane");
    VirtualTool vt = rig.at({10, 10, 15});
    const Eigen::Vector3d goal(14, 12, 14);
    Eigen::Vector3d prev_step = Eigen::Vector3d::Zero();
    bool saw_speed = false, saw_accel = false;
    int n = 0;
    for (; n < 20000 && (vt.p_M.v - goal).norm() > 1e-9; ++n) {
      ASSERT_EQ(rig.model.step(MachinePoint(goal), rig.T(), vt), Status::ok);
      const Eigen::Vector3d s = vt.step_M.v;
      for (int i = 0; i < 3; ++i) {
        const double vmax = rig.profile.axis[static_cast<std::size_t>(i)].max_speed_mm_s * rig.T();
        const double amax = rig.profile.axis[static_cast<std::size_t>(i)].max_accel_mm_s2 * rig.T() * rig.T();
        ASSERT_LE(std::abs(s[i]), vmax * (1 + kLimitCheckRelTol));
        ASSERT_LE(std::abs(s[i] - prev_step[i]), amax * (1 + kLimitCheckRelTol));
      }
      // Straight toward the goal (no overshoot: never beyond it).
      ASSERT_GE((goal - vt.p_M.v).dot(goal - Eigen::Vector3d(10, 10, 15)), -1e-12);
      saw_speed = saw_speed || vt.has(kSpeedLimited);
      saw_accel = saw_accel || vt.has(kAccelLimited);
      EXPECT_FALSE(vt.has(kCollision));
      prev_step = s;
    }
    EXPECT_LT(n, 20000) << prof;
    EXPECT_TRUE(saw_speed) << prof;
    EXPECT_TRUE(saw_accel) << prof;
    // Comes to rest there.
    ASSERT_EQ(rig.model.step(MachinePoint(goal), rig.T(), vt), Status::ok);
    EXPECT_LT(vt.step_M.norm(), 1e-9);
  }
}

TEST(CoreAnalysis, SlidesOnPlaneAndSticksWhenSticking) {
  Rig slide("sherline-2001", "plane", ContactModel::sliding);
  Rig stick("sherline-2001", "plane", ContactModel::sticking);
  const double zp = slide.info.plane_z_mm;
  VirtualTool a = slide.at({10, 10, zp + 0.02});
  VirtualTool b = stick.at({10, 10, zp + 0.02});
  // Target below the plane and to the side: sliding moves along the plane,
  // sticking stays where it was last good.
  const MachinePoint target(12, 10, zp - 1.0);
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(slide.model.step(target, slide.T(), a), Status::ok);
    ASSERT_EQ(stick.model.step(target, stick.T(), b), Status::ok);
    ASSERT_GE(a.p_M.z(), zp);
    ASSERT_GE(b.p_M.z(), zp);
  }
  EXPECT_NEAR(a.p_M.z(), zp, 1e-9);
  EXPECT_GT(a.p_M.x(), 11.0);
  EXPECT_TRUE(a.has(kCollision));
  EXPECT_NEAR(b.p_M.x(), 10.0, 0.05);
  EXPECT_TRUE(b.has(kCollision));
}

TEST(CoreAnalysis, EnvelopeClampsTheTarget) {
  Rig rig("hobby-router", "plane");
  VirtualTool vt = rig.at({90, 60, 30});
  for (int k = 0; k < 400; ++k) {
    ASSERT_EQ(rig.model.step(MachinePoint(500, -300, 90), rig.T(), vt), Status::ok);
    ASSERT_TRUE(rig.profile.inside_envelope(vt.p_M));
  }
  EXPECT_TRUE(vt.has(kEnvelopeLimited));
  EXPECT_NEAR(vt.p_M.x(), rig.profile.envelope_max_M().x(), 1e-6);
  EXPECT_NEAR(vt.p_M.y(), rig.profile.envelope_min_M().y(), 1e-6);
}

// At full speed toward the wall the tool cannot stop at once: the braking
// guard must have started braking early enough to stop in front of it.
TEST(CoreAnalysis, BrakesInFrontOfTheWallAtFullSpeed) {
  for (const char* prof : {"sherline-2001", "hobby-router"}) {
    Rig rig(prof, "thin-wall");
    const double face = rig.info.wall_min_M.x() - rig.info.tool.radius_mm;
    const double ym = 0.5 * (rig.info.wall_min_M.y() + rig.info.wall_max_M.y());
    const double z = rig.info.plane_z_mm + 1.0;
    VirtualTool vt = rig.at({rig.profile.envelope_min_M().x() + 1.0, ym, z});
    bool braked = false;
    for (int k = 0; k < 3000; ++k) {
      ASSERT_EQ(rig.model.step(MachinePoint(rig.profile.envelope_max_M().x(), ym, z), rig.T(), vt), Status::ok);
      ASSERT_LE(vt.p_M.x(), face + 1e-9) << prof << " step " << k;
      braked = braked || vt.has(kBraking);
    }
    EXPECT_TRUE(braked) << prof;
    EXPECT_NEAR(vt.p_M.x(), face, 0.01) << prof;  // ends pressed against the face
    EXPECT_LT(vt.step_M.norm(), 1e-6);
  }
}

TEST(CoreAnalysis, CheckState) {
  Rig rig("sherline-2001", "bump-ball");
  const Eigen::Vector3d c = rig.info.sphere_centre_M.v;
  EXPECT_EQ(rig.model.check_state(rig.at({1, 1, 20}), rig.T()), Status::ok);
  EXPECT_EQ(rig.model.check_state(rig.at(c), rig.T()), Status::infeasible);
  EXPECT_EQ(rig.model.check_state(rig.at({-1, 1, 20}), rig.T()), Status::outside_envelope);
  EXPECT_EQ(rig.model.check_state(rig.at({1, 1, 20}), 0.0), Status::bad_period);
  // Moving fast straight at the sphere from close by: cannot brake in time.
  // Ball centre level with the sphere centre, 1 µm from contact.
  VirtualTool vt = rig.at(
      {c.x() - rig.info.sphere_radius_mm - rig.info.tool.radius_mm - 0.001, c.y(), c.z() - rig.info.tool.radius_mm});
  vt.step_M = MachineVec(0.04, 0, 0);
  EXPECT_EQ(rig.model.check_state(vt, rig.T()), Status::infeasible);
}

TEST(CoreAnalysis, MovingStartStateStaysSafe) {
  // A state handed over while moving (check_state ok) is braked or steered
  // without ever entering the stencil.
  Rig rig("hobby-router", "bump-flat");
  const Eigen::Vector3d c = rig.info.sphere_centre_M.v;
  VirtualTool vt = rig.at({c.x() - 15.0, c.y(), c.z()});
  vt.step_M = MachineVec(0.5, 0, 0);
  ASSERT_EQ(rig.model.check_state(vt, rig.T()), Status::ok);
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(rig.model.step(MachinePoint(c.x() + 20, c.y(), c.z()), rig.T(), vt), Status::ok);
    ASSERT_GE(test::clearance(rig.info, vt.p_M.v), -1e-9);
  }
}

}  // namespace
}  // namespace telemill
