// The coupling force (§5.4): spring toward the virtual tool, damping on the
// relative velocity, buoyancy, saturation keeping direction, and the
// start-up check against the device's stable gains.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "draw.hpp"
#include "telemill/core/coupling.hpp"
#include "telemill/core/profile.hpp"

namespace telemill {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

TEST(CoreCoupling, GainsFromDeviceDefaults) {
  const DeviceProfile d = device_profile_by_name("falcon");
  const CouplingGains g = make_coupling_gains(d);
  EXPECT_DOUBLE_EQ(g.stiffness_n_per_mm, 3.0);  // 3000 N/m
  EXPECT_DOUBLE_EQ(g.damping_n_s_per_mm, 0.02);
  EXPECT_DOUBLE_EQ(g.force_limit_n, 8.0);
  EXPECT_DOUBLE_EQ(g.buoyancy_H.z(), d.grip_weight_n);
}

TEST(CoreCoupling, GainsOverDeviceLimitsRefused) {
  const DeviceProfile d = device_profile_by_name("touch");
  try {
    make_coupling_gains(d, 500.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("stiffness_n_per_m"), std::string::npos) << m;
    EXPECT_NE(m.find("400"), std::string::npos) << m;
  }
  try {
    make_coupling_gains(d, 300.0, 5.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("damping_n_s_per_m"), std::string::npos);
  }
  EXPECT_THROW(make_coupling_gains(d, std::nan("")), std::invalid_argument);
  EXPECT_THROW(make_coupling_gains(d, 0.0), std::invalid_argument);
  EXPECT_THROW(make_coupling_gains(d, 100.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(make_coupling_gains(d, 100.0, 1.0, -1e-3), std::invalid_argument);
  EXPECT_NO_THROW(make_coupling_gains(d, 400.0, 4.0));
  // A 2 ms loop halves the stable stiffness; the default follows it.
  EXPECT_THROW(make_coupling_gains(d, 300.0, 1.0, 2e-3), std::invalid_argument);
  EXPECT_NO_THROW(make_coupling_gains(d, 200.0, 1.0, 2e-3));
  EXPECT_DOUBLE_EQ(make_coupling_gains(d, -1.0, -1.0, 2e-3).stiffness_n_per_mm, 0.2);
}

TEST(CoreCoupling, SpringPullsGripTowardTool) {
  CouplingGains g;
  g.stiffness_n_per_mm = 0.4;
  g.force_limit_n = 100.0;
  CouplingOutput out;
  // Tool 2 mm above the grip: force up, 0.8 N.
  ASSERT_EQ(coupling_force(g, HapticPoint(0, 0, 0), HapticVec(), HapticPoint(0, 0, 2), HapticVec(), out), Status::ok);
  EXPECT_NEAR(out.f_H.z(), 0.8, 1e-12);
  EXPECT_FALSE(out.saturated);
  // Damping opposes the grip moving away from a still tool.
  g.damping_n_s_per_mm = 0.01;
  ASSERT_EQ(coupling_force(g, HapticPoint(0, 0, 0), HapticVec(10, 0, 0), HapticPoint(0, 0, 0), HapticVec(), out),
            Status::ok);
  EXPECT_NEAR(out.f_H.x(), -0.1, 1e-12);
  // Buoyancy alone when grip and tool coincide and are still.
  g.buoyancy_H = HapticForce(0, 0, 0.5);
  ASSERT_EQ(coupling_force(g, HapticPoint(1, 2, 3), HapticVec(), HapticPoint(1, 2, 3), HapticVec(), out), Status::ok);
  EXPECT_EQ(out.f_H, HapticForce(0, 0, 0.5));
}

TEST(CoreCoupling, SaturationKeepsDirection) {
  CouplingGains g;
  g.stiffness_n_per_mm = 1.0;
  g.force_limit_n = 3.3;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-50, 50);
  for (int i = 0; i < 10000; ++i) {
    const HapticPoint grip(testing::draw3(u, rng));
    const HapticPoint tool(testing::draw3(u, rng));
    CouplingOutput out;
    ASSERT_EQ(coupling_force(g, grip, HapticVec(), tool, HapticVec(), out), Status::ok);
    const Eigen::Vector3d raw = tool.v - grip.v;
    EXPECT_LE(out.f_H.norm(), 3.3 * (1 + 1e-12));
    if (raw.norm() > 3.3) {
      EXPECT_TRUE(out.saturated);
      EXPECT_NEAR(out.f_H.norm(), 3.3, 1e-9);
      EXPECT_NEAR(out.f_H.v.normalized().dot(raw.normalized()), 1.0, 1e-12);
    } else {
      EXPECT_FALSE(out.saturated);
      EXPECT_NEAR((out.f_H.v - raw).norm(), 0.0, 1e-12);
    }
  }
}

TEST(CoreCoupling, NonFiniteInputGivesZeroForce) {
  CouplingGains g;
  g.stiffness_n_per_mm = 1.0;
  g.force_limit_n = 5.0;
  CouplingOutput out;
  out.f_H = HapticForce(1, 1, 1);
  EXPECT_EQ(coupling_force(g, HapticPoint(kNaN, 0, 0), HapticVec(), HapticPoint(), HapticVec(), out),
            Status::non_finite_input);
  EXPECT_EQ(out.f_H, HapticForce(0, 0, 0));
  EXPECT_EQ(coupling_force(g, HapticPoint(), HapticVec(0, kInf, 0), HapticPoint(), HapticVec(), out),
            Status::non_finite_input);
  EXPECT_EQ(coupling_force(g, HapticPoint(-1e308, 0, 0), HapticVec(), HapticPoint(1e308, 0, 0), HapticVec(), out),
            Status::non_finite_input);
  EXPECT_EQ(out.f_H, HapticForce(0, 0, 0));
}

}  // namespace
}  // namespace telemill
