// Mesh stencil queries and remediation on fixed parts.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "telemill/core/profile.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "test_parts.hpp"

using telemill::MachinePoint;
using telemill::Status;
using telemill::ToolKind;
using telemill::ToolShape;
namespace tmm = telemill::mesh;

namespace {
ToolShape ball(double r = 1.5, double len = 25.0) {
  return {ToolKind::ball, r, 0.0, len};
}
ToolShape flat(double r = 1.5, double len = 25.0) {
  return {ToolKind::flat, r, 0.0, len};
}
}  // namespace

TEST(MeshStencil, BallOnBoxTopAndSides) {
  tmm::MeshStencil s({tmm::box_mesh({-5, -5, 0}, {5, 5, 4})}, ball(), -100.0, "box");
  EXPECT_FALSE(s.collides(MachinePoint(0, 0, 4.001)));
  EXPECT_TRUE(s.collides(MachinePoint(0, 0, 3.999)));
  EXPECT_FALSE(s.collides(MachinePoint(6.501, 0, 1)));
  EXPECT_TRUE(s.collides(MachinePoint(6.499, 0, 1)));
  EXPECT_TRUE(s.collides(MachinePoint(0, 0, 1)));  // tool wholly... its shank crosses the top
  EXPECT_NEAR(s.clearance_mm(MachinePoint(0, 0, 5), 10.0), 1.0, 1e-9);
  // The shank: beside the box, tip below its top, 1.49 mm from the side.
  EXPECT_TRUE(s.collides(MachinePoint(6.49, 0, -3)));
  EXPECT_FALSE(s.collides(MachinePoint(6.51, 0, -3)));
}

TEST(MeshStencil, InsideASolidIsColliding) {
  tmm::MeshStencil s({tmm::box_mesh({-50, -50, 0}, {50, 50, 80})}, ball(1.0, 5.0), -100.0, "big box");
  EXPECT_TRUE(s.collides(MachinePoint(0, 0, 10)));  // touches no face
  EXPECT_FALSE(s.collides(MachinePoint(0, 0, 81)));
  EXPECT_TRUE(s.sweep_collides(MachinePoint(0, 0, 10), MachinePoint(0, 0, 11)));
}

TEST(MeshStencil, SweepCatchesAThinWallBetweenFreeEnds) {
  const auto part = tmm::testing::thin_wall();
  for (const auto& tool : {ball(), flat()}) {
    tmm::MeshStencil s(part.bodies, tool, -100.0, "wall");
    const MachinePoint a(0, -3, 2), b(0, 3, 2);
    EXPECT_FALSE(s.collides(a));
    EXPECT_FALSE(s.collides(b));
    EXPECT_TRUE(s.sweep_collides(a, b));
    MachinePoint out;
    ASSERT_EQ(s.nearest_free(a, b, out), Status::ok);
    EXPECT_LT(out.y(), -1.7 + 1e-3);  // stopped on the near side of the wall
    EXPECT_FALSE(s.collides(out));
    EXPECT_FALSE(s.sweep_collides(a, out));
  }
}

TEST(MeshStencil, SlidesAlongAFaceToTheNearestFreePoint) {
  tmm::MeshStencil s({tmm::box_mesh({-10, -10, 0}, {10, 10, 4})}, flat(), -100.0, "box");
  MachinePoint out;
  ASSERT_EQ(s.nearest_free(MachinePoint(0, 0, 4.5), MachinePoint(1, 0.5, 3.0), out), Status::ok);
  EXPECT_NEAR(out.x(), 1.0, 1e-6);
  EXPECT_NEAR(out.y(), 0.5, 1e-6);
  EXPECT_NEAR(out.z(), 4.0, 1e-4);
  EXPECT_GE(out.z(), 4.0);
}

TEST(MeshStencil, PlaneStopsTheTip) {
  tmm::MeshStencil s({tmm::box_mesh({-1, -1, 0}, {1, 1, 1})}, ball(), 0.0, "plane");
  MachinePoint out;
  ASSERT_EQ(s.nearest_free(MachinePoint(10, 0, 1), MachinePoint(11, 0, -1), out), Status::ok);
  EXPECT_NEAR(out.x(), 11.0, 1e-9);
  EXPECT_NEAR(out.z(), 0.0, 1e-4);
  EXPECT_TRUE(s.collides(MachinePoint(10, 0, -0.01)));
}

TEST(MeshStencil, BadInputs) {
  tmm::MeshStencil s({tmm::box_mesh({-1, -1, 0}, {1, 1, 1})}, ball(), 0.0, "box");
  MachinePoint out(7, 7, 7);
  EXPECT_EQ(s.nearest_free(MachinePoint(std::numeric_limits<double>::quiet_NaN(), 0, 5), MachinePoint(0, 0, 5), out),
            Status::non_finite_input);
  EXPECT_EQ(s.nearest_free(MachinePoint(0, 0, 0.5), MachinePoint(0, 0, 5), out), Status::infeasible);
  EXPECT_EQ(out, MachinePoint(7, 7, 7));
  EXPECT_TRUE(s.collides(MachinePoint(0, std::numeric_limits<double>::infinity(), 5)));
}

// A start inside the verification margin but accepted by collides() (a
// braking step of the analysis can end there): the search must still slide.
// It used to stop every move at once, so the tool stayed put for good.
TEST(MeshStencil, SlidesFromAStartInsideTheVerificationMargin) {
  for (const ToolShape& tool : {ball(), flat(), ToolShape{ToolKind::bull_nose, 1.5, 0.5, 25.0}}) {
    tmm::MeshStencil s({tmm::box_mesh({-10, -10, 0}, {10, 10, 4})}, tool, -100.0, "box");
    const MachinePoint from(0.0, 0.0, 4.0 - 0.75e-7);  // 75 nm into the top: within collides()' 100 nm
    ASSERT_FALSE(s.collides(from));
    MachinePoint out;
    ASSERT_EQ(s.nearest_free(from, MachinePoint(1.0, 0.3, 3.5), out), Status::ok);
    EXPECT_GT(std::hypot(out.x() - from.x(), out.y() - from.y()), 1.0) << out.v.transpose();
    EXPECT_NEAR(out.z(), 4.0, 1e-3);
    EXPECT_FALSE(s.collides(out));
    EXPECT_FALSE(s.sweep_collides(from, out));
  }
}

// A flat end mill standing in a pocket's corner, its side touching both
// walls exactly and so also the top edge of the block beyond one of them:
// pushed down into the corner it must slide down. The normal at that edge
// used to be the top face's (+z), which forbids every move down, and the tool
// stayed put (a state the analysis step reached on the deep pocket).
TEST(MeshStencil, FlatToolSlidesDownAPocketCornerItTouchesExactly) {
  const auto pocket = tmm::testing::deep_pocket();  // opening x, y in [-2, 2], walls up to z = 14
  tmm::MeshStencil s(pocket.bodies, flat(1.5, 30.0), -100.0, "pocket");
  const MachinePoint from(-0.5, 0.5, 12.98);  // side on x = -2 and on y = 2
  ASSERT_FALSE(s.collides(from));
  MachinePoint out;
  ASSERT_EQ(s.nearest_free(from, MachinePoint(-0.58, 0.6, 12.73), out), Status::ok);
  EXPECT_NEAR(out.z(), 12.73, 1e-3) << out.v.transpose();
  EXPECT_NEAR(out.x(), -0.5, 1e-3);
  EXPECT_NEAR(out.y(), 0.5, 1e-3);
  EXPECT_FALSE(s.collides(out));
  EXPECT_FALSE(s.sweep_collides(from, out));
}

// A flat end mill whose side touches a pocket's wall with its bottom 1.2e-7 mm
// below the wall's top edge, rising off the rim over the wall: the straight
// move is free by sweep_collides(), so it is the answer. The search alone,
// judging with the stricter verification margin, refused it at the start.
TEST(MeshStencil, AFreeStraightMoveIsTheAnswer) {
  const auto pocket = tmm::testing::deep_pocket();
  tmm::MeshStencil s(pocket.bodies, flat(1.5, 30.0), -100.0, "pocket");
  const MachinePoint from(-0.29297402489079805, -0.49999999996728667, 13.999999878779398);
  const MachinePoint target(-0.30710164797720635, -0.54999999996728666, 14.049999878779399);
  ASSERT_FALSE(s.collides(from));
  ASSERT_FALSE(s.sweep_collides(from, target));
  MachinePoint out;
  ASSERT_EQ(s.nearest_free(from, target, out), Status::ok);
  EXPECT_EQ(out, target);
}

// A flat end mill resting on two nearly coplanar facets of a curved relief:
// the projection onto both planes is their line of intersection, which the
// normal equations cannot give for planes 1e-5 rad apart. With only the
// single planes, each goal crossed the other plane by a hair and the tool
// stayed put (a state the analysis reached on the relief).
TEST(MeshStencil, FlatToolSlidesOnTwoNearlyCoplanarFacets) {
  const telemill::MachineProfile prof = telemill::machine_profile_by_name("hobby-router");
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  auto block = tmm::testing::wavy_block(50);
  for (auto& v : block.vertices) v += base;
  tmm::MeshStencil s({block}, flat(1.5, 30.0), base.z(), "relief");
  const MachinePoint from(47.159423157168369, 31.376094019684572, 9.1736190503942883);
  const MachinePoint target(46.559423157168972, 31.053934534878934, 9.018988494374037);
  ASSERT_FALSE(s.collides(from));
  MachinePoint out;
  ASSERT_EQ(s.nearest_free(from, target, out), Status::ok);
  EXPECT_GT(distance(out, from), 0.5) << out.v.transpose();
  EXPECT_LT(distance(out, target), distance(from, target));
  EXPECT_FALSE(s.collides(out));
  EXPECT_FALSE(s.sweep_collides(from, out));
}
