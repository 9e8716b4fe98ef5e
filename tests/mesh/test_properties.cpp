// Property tests: random haptic trajectories against the mesh stencil on
// parts that are hard for remediation. The remediated tool must never
// penetrate by more than 1 um (checked with the tool shrunk by 1 um, at the
// end points and along every swept move), must never end farther from the
// target than where it started, and must reach the target when the straight
// move is free.
#include <gtest/gtest.h>

#include <iomanip>
#include <random>

#include "draw.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "test_parts.hpp"

using telemill::MachinePoint;
using telemill::Status;
using telemill::ToolKind;
using telemill::ToolShape;
namespace tmm = telemill::mesh;

namespace {

constexpr double kPenetrationMm = 1e-3;

struct WalkStats {
  int steps{0};
  int contacts{0};
};

// A haptic point wandering through the part's region, dragging a virtual
// tool that is speed-limited to max_step_mm per step before remediation.
WalkStats wander(const tmm::testing::TestPart& part, const ToolShape& tool, std::uint32_t seed, int steps,
                 double max_step_mm) {
  const tmm::MeshStencil s(part.bodies, tool, part.lo.z() - 1.0, part.name);
  const tmm::MeshStencil shrunk(s.bvh().triangles(), s.tool().eroded(kPenetrationMm), s.plane_z_mm() - kPenetrationMm,
                                "shrunk");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto random_point = [&] {
    return MachinePoint(part.lo.x() + u(rng) * (part.hi.x() - part.lo.x()),
                        part.lo.y() + u(rng) * (part.hi.y() - part.lo.y()),
                        part.lo.z() + u(rng) * (part.hi.z() - part.lo.z()));
  };
  // Start above everything.
  MachinePoint vt(0.5 * (part.lo.x() + part.hi.x()), 0.5 * (part.lo.y() + part.hi.y()), part.hi.z() + 1.0);
  EXPECT_FALSE(s.collides(vt));
  MachinePoint goal = random_point();
  MachinePoint haptic = vt;
  WalkStats run;
  for (int k = 0; k < steps; ++k) {
    if (u(rng) < 0.01) goal = random_point();
    // The haptic point heads for the goal with some jitter, often into the part.
    const telemill::MachineVec to_goal = goal - haptic;
    const double len = to_goal.norm();
    if (len > 1e-9) haptic += to_goal * (std::min(len, 0.08) / len);
    haptic +=
        telemill::MachineVec(Eigen::Vector3d(telemill::testing::draw3(u, rng) - Eigen::Vector3d::Constant(0.5))) * 0.02;
    // Speed limit (per axis), as the analysis step does before decolliding.
    Eigen::Vector3d d = (haptic - vt).v;
    for (int i = 0; i < 3; ++i) d[i] = std::clamp(d[i], -max_step_mm, max_step_mm);
    const MachinePoint target(Eigen::Vector3d(vt.v + d));
    MachinePoint out;
    const Status st = s.nearest_free(vt, target, out);
    EXPECT_EQ(st, Status::ok) << part.name << " step " << k << " from " << vt.v.transpose() << " collides "
                              << s.collides(vt) << " shrunk " << shrunk.collides(vt);
    if (st != Status::ok) break;
    const bool straight_free = !s.sweep_collides(vt, target);
    if (straight_free) {
      EXPECT_EQ(out, target) << part.name << " step " << k << std::setprecision(17) << " vt " << vt.x() << " " << vt.y()
                             << " " << vt.z() << " target " << target.x() << " " << target.y() << " " << target.z();
    } else {
      ++run.contacts;
    }
    EXPECT_LE(distance(out, target), distance(vt, target) + 1e-9) << part.name << " step " << k;
    EXPECT_FALSE(shrunk.collides(out)) << part.name << " step " << k << " penetrates at " << out.v.transpose();
    EXPECT_FALSE(shrunk.sweep_collides(vt, out)) << part.name << " step " << k << " sweeps through";
    if (::testing::Test::HasFailure()) break;
    vt = out;
    ++run.steps;
  }
  return run;
}

ToolShape ball() {
  return {ToolKind::ball, 1.5, 0.0, 30.0};
}
ToolShape flat() {
  return {ToolKind::flat, 1.5, 0.0, 30.0};
}
ToolShape bull() {
  return {ToolKind::bull_nose, 1.5, 0.5, 30.0};
}

}  // namespace

class Parts : public ::testing::TestWithParam<int> {};

TEST_P(Parts, RandomTrajectoriesNeverPenetrate) {
  const std::vector<tmm::testing::TestPart> parts{
      tmm::testing::thin_wall(),
      tmm::testing::v_corner(),
      {"wavy 40k", {tmm::testing::wavy_block(100)}, {-20, -20, 3}, {20, 20, 14}}};
  const auto& part = parts[static_cast<std::size_t>(GetParam())];
  for (const auto& tool : {ball(), flat(), bull()}) {
    const WalkStats r = wander(part, tool, 1234u + static_cast<std::uint32_t>(GetParam()), 3000, 0.05);
    EXPECT_EQ(r.steps, 3000);
    EXPECT_GT(r.contacts, 100) << part.name << ": the trajectory must actually press on the part";
  }
}

INSTANTIATE_TEST_SUITE_P(Mesh, Parts, ::testing::Values(0, 1, 2));

// The corner of the 4 mm pocket, driven by nearest_free directly (without
// the analysis step's braking guard). It used to show corner creep: the
// ball end mill crept into a wall by about 1e-7 mm per contact until, after
// 300-1600 steps, the start of a search overlapped by more than 1e-6 mm and
// nearest_free answered `infeasible`. The cause was the accuracy of the
// subset-search simplex solver on the near-flat swept hulls of a move
// tangent to a face; the Voronoi-region solver (convex/simplex.hpp) is exact there.
TEST(PartsCorner, DeepPocketCornerHoldsWithoutCreep) {
  for (std::uint32_t seed = 1235u; seed < 1241u; ++seed) {
    for (const auto& tool : {ball(), flat(), bull()}) {
      const WalkStats r = wander(tmm::testing::deep_pocket(), tool, seed, 3000, 0.05);
      EXPECT_EQ(r.steps, 3000) << "seed " << seed;
      EXPECT_GT(r.contacts, 100) << "seed " << seed << ": the trajectory must press into the pocket";
    }
  }
}
