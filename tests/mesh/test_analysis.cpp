// The analysis step (VirtualToolModel: speed-limit, decollide, speed-limit)
// running on mesh stencils: it must agree with the analytic scenes within
// the mesh's chordal error, and on hard parts it must never penetrate by more
// than 1 um (end points and swept moves) while the speed and acceleration
// limits hold.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <functional>
#include <random>

#include "telemill/core/analysis.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/core/speed_limit.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "test_parts.hpp"
#include "wander.hpp"

using namespace telemill;
using telemill::testing::could_approach;
using telemill::testing::kMaxStallSteps;
using telemill::testing::Outcome;
using telemill::testing::run;
using telemill::testing::Wander;
namespace tmm = telemill::mesh;

namespace {

constexpr double kPenetrationMm = 1e-3;
constexpr double kLongTool_mm = 200.0;  // as tall as the analytic scenes' shank

void expect_limits(const MachineProfile& prof, const std::vector<MachinePoint>& path, const std::string& what) {
  const double T = prof.update_period_s();
  const Eigen::Vector3d vmax = prof.max_speed_mm_s() * T * (1.0 + kLimitCheckRelTol);
  const Eigen::Vector3d amax = prof.max_accel_mm_s2() * T * T * (1.0 + 1e-6);
  for (std::size_t k = 1; k < path.size(); ++k) {
    const Eigen::Vector3d d = path[k].v - path[k - 1].v;
    for (int i = 0; i < 3; ++i) ASSERT_LE(std::abs(d[i]), vmax[i] + 1e-12) << what << " speed, step " << k;
    if (k >= 2) {
      const Eigen::Vector3d dd = d - (path[k - 1].v - path[k - 2].v);
      for (int i = 0; i < 3; ++i) ASSERT_LE(std::abs(dd[i]), amax[i] + 1e-12) << what << " accel, step " << k;
    }
  }
}

void expect_no_penetration(const tmm::MeshStencil& s, const std::vector<MachinePoint>& path, const std::string& what) {
  const tmm::MeshStencil shrunk(s.bvh().triangles(), s.tool().eroded(kPenetrationMm), s.plane_z_mm() - kPenetrationMm,
                                "shrunk");
  for (std::size_t k = 1; k < path.size(); ++k) {
    ASSERT_FALSE(shrunk.collides(path[k])) << what << ": penetrates at step " << k << " " << path[k].v.transpose();
    ASSERT_FALSE(shrunk.sweep_collides(path[k - 1], path[k])) << what << ": swept move " << k << " penetrates";
  }
}

// Compares the remediation of two stencils on the moves an analysis run
// makes: from each virtual-tool position of the analytic run, the next
// speed-limited candidate is decollided by both.
// True clearance of the tool (a capsule or a cylinder standing on its tip,
// kLongTool_mm tall) from the analytic sphere, in the tool's own space.
double sphere_clearance(const AnalyticSceneInfo& s, const Eigen::Vector3d& p) {
  const Eigen::Vector3d c = s.sphere_centre_M.v;
  const double r = s.tool.radius_mm;
  if (s.tool.kind == ToolKind::ball) {
    const double z0 = p.z() + r;
    const double zc = std::clamp(c.z(), z0, z0 + kLongTool_mm - r);
    return (c - Eigen::Vector3d(p.x(), p.y(), zc)).norm() - r - s.sphere_radius_mm;
  }
  const Eigen::Vector2d d(c.x() - p.x(), c.y() - p.y());
  const double dn = d.norm();
  const Eigen::Vector2d q =
      dn > r ? Eigen::Vector2d(Eigen::Vector2d(p.x(), p.y()) + d * (r / dn)) : Eigen::Vector2d(c.x(), c.y());
  const double zq = std::clamp(c.z(), p.z(), p.z() + kLongTool_mm);
  return (c - Eigen::Vector3d(q.x(), q.y(), zq)).norm() - s.sphere_radius_mm;
}

struct Agreement {
  int contacts{0};
  double worst_excess_mm{0.0};       // how much farther from the target the mesh leaves the tool
  double worst_penetration_mm{0.0};  // into the true (analytic) obstacle
  double median_offset_mm{0.0};      // between the two answers
  double p95_excess_mm{0.0};
};

// Compares the remediation of two stencils on the moves an analysis run
// makes: from each virtual-tool position of the analytic run, the next
// speed-limited candidate is decollided by both. The mesh answer must be
// about as near the target as the analytic one (never farther by more than
// the tolerance) and must not enter the true obstacle by more than it.
Agreement compare(const MachineProfile& prof, const Stencil& analytic, const Stencil& mesh,
                  const std::vector<MachinePoint>& path, const std::vector<MachinePoint>& haptic,
                  const std::function<double(const Eigen::Vector3d&)>& true_clearance) {
  const StepLimits lim = make_step_limits(prof.max_speed_mm_s(), prof.max_accel_mm_s2(), prof.update_period_s());
  Agreement g;
  std::vector<double> offsets, excesses;
  for (std::size_t k = 0; k + 1 < path.size(); ++k) {
    const Eigen::Vector3d c1 = path[k].v + limit_speed(haptic[k].v - path[k].v, lim.max_step_mm, nullptr);
    MachinePoint a, m;
    EXPECT_EQ(analytic.nearest_free(path[k], MachinePoint(c1), a), Status::ok);
    EXPECT_EQ(mesh.nearest_free(path[k], MachinePoint(c1), m), Status::ok) << k;
    if (a.v == c1) continue;
    ++g.contacts;
    const double excess = (m.v - c1).norm() - (a.v - c1).norm();
    g.worst_excess_mm = std::max(g.worst_excess_mm, excess);
    excesses.push_back(excess);
    if (excess > 0.01 && std::getenv("MESH_DEBUG")) {
      std::printf(
          "MeshStencil from(%.17g, %.17g, %.17g), c1(%.17g, %.17g, %.17g); analytic %.17g %.17g %.17g mesh %.17g %.17g "
          "%.17g\n",
          path[k].x(), path[k].y(), path[k].z(), c1.x(), c1.y(), c1.z(), a.x(), a.y(), a.z(), m.x(), m.y(), m.z());
    }
    g.worst_penetration_mm = std::max(g.worst_penetration_mm, -true_clearance(m.v));
    offsets.push_back(distance(a, m));
  }
  if (!offsets.empty()) {
    std::nth_element(offsets.begin(), offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2), offsets.end());
    g.median_offset_mm = offsets[offsets.size() / 2];
    std::sort(excesses.begin(), excesses.end());
    g.p95_excess_mm = excesses[excesses.size() * 95 / 100];
  }
  return g;
}

std::vector<MachinePoint> haptic_points(Wander w, int steps) {
  std::vector<MachinePoint> h;
  for (int k = 0; k < steps; ++k) h.push_back(w.next());
  return h;
}

// The hard parts (thin wall, deep pocket, V-groove), placed on the hobby
// router's table, and the three tools every run on them uses.
Eigen::Vector3d table_base(const MachineProfile& prof) {
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  return Eigen::Vector3d(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
}
std::vector<tmm::testing::TestPart> hard_parts(const Eigen::Vector3d& base) {
  std::vector<tmm::testing::TestPart> parts{tmm::testing::thin_wall(), tmm::testing::deep_pocket(),
                                            tmm::testing::v_corner()};
  for (auto& part : parts) {
    for (auto& b : part.bodies) {
      for (auto& v : b.vertices) v += base;
    }
  }
  return parts;
}
const std::array<ToolShape, 3> kThreeTools{ToolShape{ToolKind::ball, 1.5, 0.0, 30.0},
                                           ToolShape{ToolKind::flat, 1.5, 0.0, 30.0},
                                           ToolShape{ToolKind::bull_nose, 1.5, 0.5, 30.0}};

// 4000 steps of a hand wandering over and into a placed part, from 1 mm
// above it.
Outcome run_on_part(const VirtualToolModel& m, const tmm::testing::TestPart& part, const Eigen::Vector3d& base,
                    std::uint32_t seed) {
  const Wander w(seed, part.lo + base, part.hi + base, 0.5);
  const MachinePoint start(Eigen::Vector3d(base + Eigen::Vector3d(0.0, 0.0, part.hi.z() + 1.0)));
  return run(m, start, w, 4000);
}

}  // namespace

// Mesh versions of the analytic sphere bump (ball and flat end mill) give the
// same remediation as the analytic scene within the chordal error.
class BumpAgreement : public ::testing::TestWithParam<const char*> {};

TEST_P(BumpAgreement, MeshRemediationMatchesTheAnalyticOne) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  AnalyticSceneInfo info = analytic_scene_info(GetParam(), prof);
  ASSERT_TRUE(info.has_sphere);
  const auto analytic = make_analytic_scene(info);
  const double R = info.sphere_radius_mm;
  const tmm::TriangleMesh sphere = tmm::uv_sphere(info.sphere_centre_M.v, R, 90, 180);
  const double chord = tmm::sphere_chordal_error(sphere, info.sphere_centre_M.v, R);
  ToolShape tool = info.tool;
  tool.length_mm = kLongTool_mm;
  const auto mesh =
      std::make_shared<tmm::MeshStencil>(std::vector<tmm::TriangleMesh>{sphere}, tool, info.plane_z_mm, "mesh bump");
  const VirtualToolModel a(prof, analytic, ContactModel::sliding);
  const VirtualToolModel m(prof, mesh, ContactModel::sliding);
  const Eigen::Vector3d c = info.sphere_centre_M.v;
  const Eigen::Vector3d span(R * 1.6, R * 1.6, R * 1.2);
  const Wander w(99, c - span, Eigen::Vector3d(c + Eigen::Vector3d(span.x(), span.y(), R + 5.0)), 0.4);
  const MachinePoint start(c.x(), c.y(), c.z() + R + 8.0);
  const int steps = 800;
  const Outcome oa = run(a, start, w, steps);
  EXPECT_LE(oa.longest_stall, kMaxStallSteps) << "analytic: stuck until step " << oa.longest_stall_end;
  ASSERT_EQ(oa.path.size(), static_cast<std::size_t>(steps) + 1);
  const Agreement g = compare(prof, *analytic, *mesh, oa.path, haptic_points(w, steps),
                              [&](const Eigen::Vector3d& p) { return sphere_clearance(info, p); });
  EXPECT_GT(g.contacts, 150) << "the trajectory must press on the bump";
  // The mesh is inscribed in the sphere, so its configuration-space obstacle
  // lies within the chordal error inside the analytic one.
  // Safety is exact: the mesh answer never enters the true obstacle by more
  // than the chordal error. Optimality: the answers agree within a few
  // chordal errors (the analytic slide is itself one pass), and the mesh
  // answer is as near the target as the analytic one within the chordal
  // error in 95% of contacts. A ball never falls short by more than that;
  // a flat end mill sliding down the faceted equator can stop short on a
  // facet edge for a step (known limit, docs/mesh.md), bounded by one step.
  EXPECT_LE(g.worst_penetration_mm, chord + 1e-6) << "chordal error " << chord << " mm";
  EXPECT_LE(g.median_offset_mm, 5.0 * chord);
  EXPECT_LE(g.p95_excess_mm, chord + 1e-4);
  if (info.tool.kind == ToolKind::ball) {
    EXPECT_LE(g.worst_excess_mm, chord + 1e-4);
  } else {
    EXPECT_LE(g.worst_excess_mm, 0.6);
  }
  std::printf(
      "%s: chordal error %.3g mm; over %d contacts: worst excess distance %.3g mm, worst penetration of "
      "the true sphere %.3g mm, median offset from the analytic answer %.3g mm, p95 excess %.3g mm\n",
      GetParam(), chord, g.contacts, g.worst_excess_mm, g.worst_penetration_mm, g.median_offset_mm, g.p95_excess_mm);
  // The full analysis step on the mesh keeps the limits and never penetrates.
  const Outcome om = run(m, start, w, steps);
  EXPECT_LE(om.longest_stall, kMaxStallSteps) << "mesh: stuck until step " << om.longest_stall_end;
  EXPECT_GT(om.collisions, 150);
  expect_limits(prof, om.path, GetParam());
  expect_no_penetration(*mesh, om.path, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Mesh, BumpAgreement, ::testing::Values("bump-ball", "bump-flat"));

TEST(ThinWallAgreement, MeshWallStopsLikeTheAnalyticWall) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const AnalyticSceneInfo info = analytic_scene_info("thin-wall", prof);
  ASSERT_TRUE(info.has_wall);
  const auto analytic = make_analytic_scene(info);
  ToolShape tool = info.tool;
  tool.length_mm = kLongTool_mm;
  const auto mesh = std::make_shared<tmm::MeshStencil>(
      std::vector<tmm::TriangleMesh>{tmm::box_mesh(info.wall_min_M.v, info.wall_max_M.v)}, tool, info.plane_z_mm,
      "mesh wall");
  const VirtualToolModel a(prof, analytic, ContactModel::sliding);
  const VirtualToolModel m(prof, mesh, ContactModel::sliding);
  const Eigen::Vector3d lo = info.wall_min_M.v, hi = info.wall_max_M.v;
  // Back and forth across the wall, below its top: one step (0.6 mm) is more
  // than the wall's configuration-space thickness (0.4 mm).
  const Wander w(5, Eigen::Vector3d(lo.x() - 6.0, lo.y() + 2.0, info.plane_z_mm),
                 Eigen::Vector3d(hi.x() + 6.0, hi.y() - 2.0, hi.z() - 1.0), 0.8);
  const MachinePoint start(lo.x() - 3.0, 0.5 * (lo.y() + hi.y()), hi.z() - 2.0);
  const int steps = 2000;
  const Outcome oa = run(a, start, w, steps);
  EXPECT_LE(oa.longest_stall, kMaxStallSteps) << "analytic: stuck until step " << oa.longest_stall_end;
  ASSERT_EQ(oa.path.size(), static_cast<std::size_t>(steps) + 1);
  const Eigen::Vector3d wlo = info.wall_min_M.v, whi = info.wall_max_M.v;
  const double r = info.tool.radius_mm;
  const Agreement g = compare(prof, *analytic, *mesh, oa.path, haptic_points(w, steps), [&](const Eigen::Vector3d& p) {
    // Capsule from p + r up, against the box.
    const double dx = std::max({wlo.x() - p.x(), 0.0, p.x() - whi.x()});
    const double dy = std::max({wlo.y() - p.y(), 0.0, p.y() - whi.y()});
    const double dz = std::max(0.0, p.z() + r - whi.z());
    return std::sqrt(dx * dx + dy * dy + dz * dz) - r;
  });
  EXPECT_GT(g.contacts, 100);
  // A box is exact as a mesh: only the skin differs.
  EXPECT_LE(g.worst_excess_mm, 1e-4);
  EXPECT_LE(g.worst_penetration_mm, 1e-6);
  EXPECT_LE(g.median_offset_mm, 1e-4);
  const Outcome om = run(m, start, w, steps);
  EXPECT_LE(om.longest_stall, kMaxStallSteps) << "mesh: stuck until step " << om.longest_stall_end;
  EXPECT_GT(om.collisions, 100);
  for (const auto& p : om.path) ASSERT_LT(p.x(), lo.x()) << "crossed the wall";
  expect_limits(prof, om.path, "thin wall");
  expect_no_penetration(*mesh, om.path, "thin wall");
}

// Hard parts, three tools, the full analysis step.
class HardParts : public ::testing::TestWithParam<int> {};

TEST_P(HardParts, NeverPenetratesAndKeepsTheLimits) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const Eigen::Vector3d base = table_base(prof);
  const auto part = hard_parts(base)[static_cast<std::size_t>(GetParam())];
  for (const ToolShape& tool : kThreeTools) {
    const auto mesh = std::make_shared<tmm::MeshStencil>(part.bodies, tool, base.z(), part.name);
    const VirtualToolModel m(prof, mesh, ContactModel::sliding);
    const Outcome o = run_on_part(m, part, base, 17u + static_cast<std::uint32_t>(GetParam()));
    EXPECT_GT(o.collisions, 200) << part.name;
    EXPECT_LE(o.longest_stall, kMaxStallSteps) << part.name << ": stuck until step " << o.longest_stall_end;
    expect_limits(prof, o.path, part.name);
    expect_no_penetration(*mesh, o.path, part.name);
  }
}

INSTANTIATE_TEST_SUITE_P(Mesh, HardParts, ::testing::Values(0, 1, 2));

// A part of a million triangles, generated here.
TEST(MillionTriangles, NeverPenetratesAndKeepsTheLimits) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  auto part = tmm::testing::big_wavy();
  for (auto& v : part.bodies[0].vertices) v += base;
  ASSERT_GE(part.bodies[0].size(), 1'000'000u);
  for (const ToolShape tool : {ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0}}) {
    const auto mesh = std::make_shared<tmm::MeshStencil>(part.bodies, tool, base.z(), part.name);
    const VirtualToolModel m(prof, mesh, ContactModel::sliding);
    const Wander w(3, part.lo + base, part.hi + base, 0.5);
    const MachinePoint start(Eigen::Vector3d(base + Eigen::Vector3d(0.0, 0.0, part.hi.z() + 1.0)));
    const Outcome o = run(m, start, w, 1500);
    EXPECT_GT(o.collisions, 300) << (tool.kind == ToolKind::ball ? "ball" : "flat");
    EXPECT_LE(o.longest_stall, kMaxStallSteps) << "stuck until step " << o.longest_stall_end;
    expect_limits(prof, o.path, part.name);
    expect_no_penetration(*mesh, o.path, part.name);
  }
}

// The tool keeps following the hand over a curved part. A braking or
// acceleration-scaled step is checked by sweep_collides() alone, so it can
// end inside the margin nearest_free() verifies its results with; searched
// from there with that margin, every move stopped at once and the tool stayed
// put for good (on this relief within 1400 steps, with every tool).
TEST(Liveness, TheToolKeepsFollowingTheHandOverACurvedPart) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  auto block = tmm::testing::wavy_block(50);
  for (auto& v : block.vertices) v += base;
  for (const ToolShape tool : {ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0},
                               ToolShape{ToolKind::bull_nose, 1.5, 0.5, 30.0}}) {
    const auto mesh =
        std::make_shared<tmm::MeshStencil>(std::vector<tmm::TriangleMesh>{block}, tool, base.z(), "relief");
    const VirtualToolModel m(prof, mesh, ContactModel::sliding);
    for (std::uint32_t seed : {1u, 2u, 3u}) {
      // Over and into the relief (its top is 3.7 to 8.3 mm above the base).
      const Wander w(seed, base + Eigen::Vector3d(-20, -20, 2), base + Eigen::Vector3d(20, 20, 7), 0.5);
      const MachinePoint start(Eigen::Vector3d(base + Eigen::Vector3d(0.0, 0.0, 16.0)));
      const Outcome o = run(m, start, w, 3000);
      ASSERT_EQ(o.path.size(), 3001u);
      EXPECT_GT(o.collisions, 1000) << "seed " << seed;
      EXPECT_LE(o.longest_stall, kMaxStallSteps) << "seed " << seed << ": stuck until step " << o.longest_stall_end;
    }
  }
}

namespace {

// One of the hard parts with a tool, and the analysis step on it.
struct OnHardPart {
  OnHardPart(int part_index, const ToolShape& tool)
      : prof(machine_profile_by_name("hobby-router")),
        part(hard_parts(table_base(prof))[static_cast<std::size_t>(part_index)]),
        mesh(std::make_shared<tmm::MeshStencil>(part.bodies, tool, table_base(prof).z(), part.name)),
        model(prof, mesh, ContactModel::sliding) {}
  MachineProfile prof;
  tmm::testing::TestPart part;
  std::shared_ptr<tmm::MeshStencil> mesh;
  VirtualToolModel model;
};

// A state a survey run stood still in: the tool at rest at p_M, the hand at
// hand_M, on one of the hard parts.
struct RecordedStall {
  int part;
  Eigen::Vector3d p_M, hand_M;
};

// From the recorded state, one analysis step with `tool` moves the tool
// nearer the hand along a free sweep, where a free short move would.
void expect_leaves(const ToolShape& tool, const RecordedStall& r) {
  const OnHardPart on(r.part, tool);
  VirtualTool vt;
  vt.p_M = MachinePoint(r.p_M);
  ASSERT_EQ(on.model.check_state(vt, on.prof.update_period_s()), Status::ok) << on.part.name;
  ASSERT_TRUE(could_approach(*on.mesh, r.p_M, r.hand_M)) << on.part.name;
  const MachinePoint before = vt.p_M;
  ASSERT_EQ(on.model.step(MachinePoint(r.hand_M), on.prof.update_period_s(), vt), Status::ok) << on.part.name;
  EXPECT_GT(distance(vt.p_M, before), 1e-4) << on.part.name << " from " << r.p_M.transpose() << ": the tool stayed put";
  EXPECT_LT((r.hand_M - vt.p_M.v).norm(), (r.hand_M - before.v).norm()) << on.part.name;
  EXPECT_FALSE(on.mesh->sweep_collides(before, vt.p_M)) << on.part.name;
}

// A state a survey run stood still in, inside the touch margin: the tool at
// p_M moving by step_M, the hand at hand_M.
struct RecordedInside {
  int part;
  Eigen::Vector3d p_M, step_M, hand_M;
};

// From the recorded state, which collides(), the tool with `tool` moves off
// within five analysis steps, nearer the hand and penetrating nothing.
void expect_leaves_the_margin(const ToolShape& tool, const RecordedInside& r) {
  const OnHardPart on(r.part, tool);
  ASSERT_TRUE(on.mesh->collides(MachinePoint(r.p_M))) << on.part.name << ": the state must lie inside the margin";
  VirtualTool vt;
  vt.p_M = MachinePoint(r.p_M);
  vt.step_M = MachineVec(r.step_M);
  std::vector<MachinePoint> path{vt.p_M};
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(on.model.step(MachinePoint(r.hand_M), on.prof.update_period_s(), vt), Status::ok) << on.part.name;
    path.push_back(vt.p_M);
  }
  // It may slide on inside the margin (by some 1e-10 mm), but not deeper.
  EXPECT_GT(distance(path.back(), path.front()), 0.1) << on.part.name << ": the tool stayed put";
  EXPECT_LT((r.hand_M - vt.p_M.v).norm(), (r.hand_M - r.p_M).norm()) << on.part.name;
  expect_no_penetration(*on.mesh, path, on.part.name);
}

}  // namespace

// A bull-nose tool that touches a face within rounding and is drawn away
// from it moves. GJK on the hull of the move put the swept tool 1e-10 mm
// inside the face it leaves, so every move was refused and the tool stood
// still for 98 and 99 steps (states recorded from the survey below: the thin
// wall, seed 121, and the deep pocket, seed 200). Decided in the plane, as
// a bull-nose tool's tests against its side now are, both states lie a
// rounding inside the touch tool (they collide()), so they are left as
// starts inside the margin are.
TEST(Liveness, AToolTouchingAFaceWithinRoundingLeavesIt) {
  for (const RecordedStall& r : {RecordedStall{0,
                                               {44.696691268562141, 39.199999899732084, 8.8711440243527591},
                                               {44.797024848460666, 39.419165913608055, 9.1814299115914739}},
                                 RecordedStall{1,
                                               {49.499999900000496, 38.000000100000136, 13.544742735540181},
                                               {47.709743995382553, 40.482969781072946, 9.2879143239809796}}})
    expect_leaves_the_margin(kThreeTools[2], RecordedInside{r.part, r.p_M, Eigen::Vector3d::Zero(), r.hand_M});
}

// A flat end mill resting on a face a rounding inside the touch margin,
// where the search judges its moves with the touch tool, moves once the hand
// draws it away. Its judge's tests are exact (cylinder_within), and the
// start cleared the judge by 7e-12 and 5e-12 mm on the top faces of the thin
// wall (seed 121) and the V-groove (seed 214): a slide along the face on
// GJK's contact normal, off by 1e-9 rad, sank 3.5e-10 mm into it and was
// refused, and the tool stood still for 96 and 213 steps. On the thin
// wall's side, the search's advancement by GJK's distance, good to 1e-9 mm,
// carried a start 1.1e-10 mm off the judge 4e-10 mm past it (seed 743, 70
// steps). States recorded from the survey below.
TEST(Liveness, AFlatEndMillARoundingFromItsJudgeLeaves) {
  for (const RecordedStall& r :
       {RecordedStall{
            0, {44.710028623981152, 39.090139392697978, 9.9999999000071469}, {45.758920, 39.672461, 9.078481}},
        RecordedStall{2,
                      {49.026629894642461, 33.991893784023695, 11.999999900004852},
                      {54.994625871058538, 34.982508333001022, 11.91869818552421}},
        RecordedStall{
            0, {45.32846265835812, 35.800000099889644, 9.8890230037723299}, {44.085735, 36.577886, 14.193835}}})
    expect_leaves(kThreeTools[1], r);
}

// A flat end mill whose bottom rim rests on the top face of a wall, a hair
// past its edge (1.7e-6 mm over it, 5.7e-9 mm below the face), slides along
// the top towards a hand inside the wall. Its core touches, so the contact
// normal comes from a shrunk copy; shrunk by 1e-5 mm the rim lay wholly off
// the face, past the edge, and the edge's slanted normal forbade the slide
// over the top while the wall's side forbade the way down: the tool stood
// still for 167 steps (state recorded from the survey below: the deep
// pocket, seed 1037). Shrunk by 1e-6 mm first, the rim still lies over the
// face, and the face's normal lets the tool slide.
TEST(Liveness, AFlatEndMillOnAWallsTopJustPastItsEdgeSlidesAlongTheTop) {
  expect_leaves(kThreeTools[1], RecordedStall{1,
                                              {49.499998260426722, 37.20343493544798, 15.999999994342991},
                                              {47.393793703007404, 39.24053849468234, 11.413095492391392}});
}

// A flat end mill that a braking step left inside the touch margin (a
// braking step lands inside a sweep an earlier step verified, and GJK on that
// sweep's hull is only good to about 1e-10 mm) moves again once the hand
// draws it away. The search from there loosened to the start tool, but the
// braking guard judged its answers with the touch tool, which every move
// from such a start hits: the tool stood still for 75 and 129 steps (states
// recorded from the survey: the thin wall, seed 204, and the deep pocket,
// seed 135).
TEST(Liveness, AToolLeftInsideTheTouchMarginLeavesIt) {
  expect_leaves_the_margin(kThreeTools[1],
                           RecordedInside{0,
                                          {54.324678455197919, 39.199999898776412, 4.9765615598168136},
                                          {0.0, 0.0, 0.0},
                                          {45.077837245928599, 35.973052664273624, 12.062203307565323}});
  expect_leaves_the_margin(kThreeTools[1],
                           RecordedInside{1,
                                          {50.50000010015296, 38.000000099995589, 12.437851573699753},
                                          {2.3438730181809877e-11, 9.7405252046157662e-11, 0.023671875142356719},
                                          {53.590090499728426, 39.25118124239988, 18.906495771790627}});
}

// A bull-nose tool resting against a wall's side 1.00056e-7 mm deep, 5.6e-11
// mm inside the touch tool, leaves along the wall. GJK, good to 1e-9 mm,
// called the start free by the touch tool, so it was not taken for one
// inside the margin, and met the wall at the start on every move the
// braking guard checked from there: the tool stood still for 32 and 30
// steps (states recorded from the survey below: the thin wall, seeds 1096
// and 1344). The tests against its side are now decided in the plane
// (cylinder_verdict in narrow_phase.hpp), exactly, so the start lies inside
// the margin and is searched and judged with a looser start tool.
TEST(Liveness, ABullNoseToolARoundingInsideTheTouchToolLeavesIt) {
  expect_leaves_the_margin(kThreeTools[2], RecordedInside{0,
                                                          {48.30537841381571, 35.800000100056167, 6.2822606618309731},
                                                          {0.0, 0.0, 0.0},
                                                          {46.848416482637063, 41.94867605632102, 2.2805281435995357}});
  expect_leaves_the_margin(kThreeTools[2],
                           RecordedInside{0,
                                          {42.539564223075018, 35.800000099999338, 4.9288228058186059},
                                          {0.0, 0.0, 0.0},
                                          {48.933388597296215, 38.235657308986134, 14.030784621291811}});
}

const char* kind_name(ToolKind k) {
  return k == ToolKind::ball ? "ball" : k == ToolKind::flat ? "flat" : "bull-nose";
}

// A survey, not part of the suite (run it with --gtest_also_run_disabled_tests
// --gtest_filter='*Survey*'): the hard parts with three tools on many more
// seeds than HardParts draws, SURVEY_SEEDS seeds from SURVEY_SEED0 (8 from
// 100 by default), printing each run's longest stall and a summary. Stalls
// are counted, not asserted: it measures how often the rarer ways of
// standing still occur. Penetration is still asserted.
TEST(LivenessSurvey, DISABLED_HardPartsOnManySeeds) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const Eigen::Vector3d base = table_base(prof);
  const auto env_int = [](const char* name, int fallback) {
    const char* v = std::getenv(name);
    return v ? std::atoi(v) : fallback;
  };
  const int seed0 = env_int("SURVEY_SEED0", 100), seeds = env_int("SURVEY_SEEDS", 8);
  int runs = 0, stalled = 0, longest = 0;
  for (const auto& part : hard_parts(base)) {
    for (const ToolShape& tool : kThreeTools) {
      const auto mesh = std::make_shared<tmm::MeshStencil>(part.bodies, tool, base.z(), part.name);
      const VirtualToolModel m(prof, mesh, ContactModel::sliding);
      for (int seed = seed0; seed < seed0 + seeds; ++seed) {
        const Outcome o = run_on_part(m, part, base, static_cast<std::uint32_t>(seed));
        ++runs;
        stalled += o.longest_stall > kMaxStallSteps;
        longest = std::max(longest, o.longest_stall);
        std::printf("%s, %s, seed %d: longest stall %d (ending at step %d)\n", part.name.c_str(), kind_name(tool.kind),
                    seed, o.longest_stall, o.longest_stall_end);
        expect_no_penetration(*mesh, o.path, part.name);
      }
    }
  }
  std::printf("survey: %d runs, %d stalled for more than %d steps, longest %d\n", runs, stalled, kMaxStallSteps,
              longest);
}
