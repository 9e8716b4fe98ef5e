// The FCL guard against the station's own swept query (common/mesh's
// MeshStencil, exact tests on its own box tree) on random moves near the
// surface of a part, fixed seed, for every tool: where the station says the
// move is free the guard never refuses it, and where the part enters the
// tool deeper than the guard's resolution (the station's query with the tool
// shrunk by that much says so) the guard refuses it. Between the two is the
// tolerance band, where either answer is right.

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "draw.hpp"
#include "guard_support.hpp"
#include "telemill/machine_site/fcl_part_guard.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "telemill/mesh/shapes.hpp"
#include "telemill/mesh/triangle_bvh.hpp"

namespace telemill::machine_site::test {
namespace {

struct ToolCase {
  const char* name;
  ToolShape tool;
};

class GuardAgreesWithStation : public ::testing::TestWithParam<ToolCase> {};

TEST_P(GuardAgreesWithStation, RandomMovesNearTheSurface) {
  const ToolShape tool = GetParam().tool;
  // A wavy relief (9,800 triangles) with a square post on it: curved
  // surfaces, vertical walls, edges and corners.
  const std::vector<mesh::TriangleMesh> bodies = {
      mesh::heightfield_solid(-20, 20, -20, 20, 70, 70, -5.0,
                              [](double x, double y) { return 0.8 * std::sin(0.4 * x) * std::cos(0.3 * y); }),
      mesh::box_mesh({4, 4, -4}, {8, 8, 3})};
  const mesh::MeshStencil station(bodies, tool, -100.0, "relief");
  FclPartGuard guard(bodies, tool, -100.0, "relief");
  FclGuardOptions no_cull;
  no_cull.plane_cull = false;
  FclPartGuard plain(bodies, tool, -100.0, "relief", no_cull);
  std::vector<mesh::Triangle> all;
  for (const auto& b : bodies) {
    const auto t = mesh::triangles_of(b);
    all.insert(all.end(), t.begin(), t.end());
  }
  const double band_mm = guard.resolution_mm() + 1e-4;
  const mesh::MeshStencil deep(all, mesh::ToolModel::from(tool).eroded(band_mm), -100.0, "relief, shrunk");

  std::mt19937 rng(20261221);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  int free_n = 0, deep_n = 0, band_n = 0, band_refused = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector2d xy = telemill::testing::draw2(u, rng) * 14.0;
    // The tool resting on the part there.
    double lo = -6.0, hi = 5.0;
    for (int it = 0; it < 50; ++it) {
      const double z = 0.5 * (lo + hi);
      (station.collides(MachinePoint(xy.x(), xy.y(), z)) ? lo : hi) = z;
    }
    const MachinePoint a(xy.x(), xy.y(), hi + 0.06 * u01(rng));
    if (station.collides(a)) continue;
    Eigen::Vector3d dir = telemill::testing::draw3(u, rng);
    if (dir.norm() < 1e-3) continue;
    dir.normalize();
    const MachinePoint b(Eigen::Vector3d(a.v + dir * (0.6 * u01(rng))));
    const bool station_free = !station.sweep_collides(a, b);
    const bool deep_hit = deep.sweep_collides(a, b);
    const bool refused = guard.check_move(a, b).enters();
    EXPECT_EQ(refused, plain.check_move(a, b).enters()) << "the plane cull changed an answer";
    if (station_free) {
      ++free_n;
      EXPECT_FALSE(refused) << "station says free: " << a.v.transpose() << " -> " << b.v.transpose();
    } else if (deep_hit) {
      ++deep_n;
      EXPECT_TRUE(refused) << "enters deeper than " << band_mm << " mm: " << a.v.transpose() << " -> "
                           << b.v.transpose();
    } else {
      ++band_n;
      band_refused += refused;
    }
  }
  std::printf("%s: %d free, %d deeper than %.4f mm, %d in the band (%d of them refused); %llu GJK failures\n",
              GetParam().name, free_n, deep_n, band_mm, band_n, band_refused,
              static_cast<unsigned long long>(guard.gjk_failures()));
  EXPECT_GT(free_n, 500);
  EXPECT_GT(deep_n, 500);
  EXPECT_GT(band_n, 0) << "moves near contact were drawn";
}

INSTANTIATE_TEST_SUITE_P(Tools, GuardAgreesWithStation,
                         ::testing::Values(ToolCase{"ball", {ToolKind::ball, 1.5, 0.0, 30.0}},
                                           ToolCase{"flat", {ToolKind::flat, 1.5, 0.0, 30.0}},
                                           ToolCase{"bull_nose", {ToolKind::bull_nose, 1.5, 0.5, 30.0}}),
                         [](const ::testing::TestParamInfo<ToolCase>& i) { return std::string(i.param.name); });

}  // namespace
}  // namespace telemill::machine_site::test
