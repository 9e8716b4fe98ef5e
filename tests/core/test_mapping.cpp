// Haptic <-> machine mapping: scale and clutch (re-homing the device while
// the tool stays put).

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "draw.hpp"
#include "telemill/core/mapping.hpp"

namespace telemill {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

TEST(CoreMapping, ScaleAndRoundTrip) {
  const HapticMachineMap m(10.0, MachineVec(1, 2, 3));
  const MachinePoint p = m.to_machine(HapticPoint(100, -50, 20));
  EXPECT_DOUBLE_EQ(p.x(), 11.0);
  EXPECT_DOUBLE_EQ(p.y(), -3.0);
  EXPECT_DOUBLE_EQ(p.z(), 5.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-200, 200);
  for (int i = 0; i < 1000; ++i) {
    const HapticPoint h(testing::draw3(u, rng));
    const HapticPoint back = m.to_haptic(m.to_machine(h));
    EXPECT_NEAR(distance(back, h), 0.0, 1e-12);
  }
  // Vectors scale without the offset.
  const MachineVec d = m.to_machine(HapticVec(10, 0, 0));
  EXPECT_DOUBLE_EQ(d.x(), 1.0);
}

TEST(CoreMapping, BadScaleRefused) {
  EXPECT_THROW(HapticMachineMap(0.0), std::invalid_argument);
  EXPECT_THROW(HapticMachineMap(-1.0), std::invalid_argument);
  EXPECT_THROW(HapticMachineMap(std::nan("")), std::invalid_argument);
  EXPECT_THROW(HapticMachineMap(1.0, MachineVec(kInf, 0, 0)), std::invalid_argument);
  HapticMachineMap m(10.0);
  EXPECT_FALSE(m.set_scale(0.0, HapticPoint(1, 2, 3)));
  EXPECT_FALSE(m.set_scale(5.0, HapticPoint(kNaN, 2, 3)));
  EXPECT_DOUBLE_EQ(m.scale(), 10.0);
}

TEST(CoreMapping, ClutchRehomesWithoutMovingTheTool) {
  // Operator holds the clutch, moves the grip from A to B, releases: the
  // machine point under the grip is the same before and after.
  HapticMachineMap m(10.0);
  const HapticPoint a(50, 60, 70);
  const MachinePoint tool = m.to_machine(a);
  const HapticPoint b(-30, 0, 10);
  m.anchor(b, tool);
  EXPECT_NEAR(distance(m.to_machine(b), tool), 0.0, 1e-12);
  // After release, moving the grip by d moves the target by d / scale.
  const MachinePoint moved = m.to_machine(b + HapticVec(10, 0, 0));
  EXPECT_NEAR(moved.x() - tool.x(), 1.0, 1e-12);
}

TEST(CoreMapping, SetScaleKeepsPointUnderGrip) {
  HapticMachineMap m(10.0, MachineVec(5, 5, 5));
  const HapticPoint g(12, -7, 3);
  const MachinePoint before = m.to_machine(g);
  ASSERT_TRUE(m.set_scale(4.0, g));
  EXPECT_NEAR(distance(m.to_machine(g), before), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.scale(), 4.0);
}

}  // namespace
}  // namespace telemill
