// The cycle queries of the mesh stencil, and the analysis step on it, do
// not allocate once the thread has made its first query, which allocates
// the thread's caches: the counting allocator (tests/support) watches them.
#include <gtest/gtest.h>

#include <random>
#include <thread>

#include "alloc_counter.hpp"
#include "draw.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "test_parts.hpp"

using namespace telemill;
namespace tmm = telemill::mesh;

TEST(MeshAlloc, QueriesAndAnalysisStepDoNotAllocate) {
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  auto part = tmm::testing::v_corner();
  for (auto& b : part.bodies) {
    for (auto& v : b.vertices) v += base;
  }
  for (const ToolShape tool : {ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0},
                               ToolShape{ToolKind::bull_nose, 1.5, 0.5, 30.0}}) {
    const auto s = std::make_shared<tmm::MeshStencil>(part.bodies, tool, base.z(), "v corner");
    const VirtualToolModel model(prof, s, ContactModel::sliding);
    VirtualTool vt;
    vt.p_M = MachinePoint(Eigen::Vector3d(base + Eigen::Vector3d(0, 0, 14)));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int contacts = 0;
    (void)s->collides(vt.p_M);  // the thread's caches, if this is its first query
    const std::uint64_t before = telemill::test::thread_allocations();
    for (int k = 0; k < 600; ++k) {
      const Eigen::Vector3d r = telemill::testing::draw3(u, rng);
      const MachinePoint target(Eigen::Vector3d(base + Eigen::Vector3d(6 * r.x(), 6 * r.y(), 2 + 3 * r.z())));
      ASSERT_EQ(model.step(target, prof.update_period_s(), vt), Status::ok);
      contacts += vt.has(kCollision);
      MachinePoint out;
      (void)s->nearest_free(vt.p_M, target, out);
      (void)s->collides(target);
      (void)s->sweep_collides(vt.p_M, target);
      (void)s->clearance_mm(target, 5.0);
    }
    EXPECT_EQ(telemill::test::thread_allocations() - before, 0u);
    EXPECT_GT(contacts, 50);
  }
}

// A thread's caches are made at its first query, in one allocation, and
// only then: a thread that never asks a stencil anything holds none.
TEST(MeshAlloc, AThreadsFirstQueryAllocatesItsCachesOnce) {
  const auto part = tmm::testing::v_corner();
  const tmm::MeshStencil s(part.bodies, ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, -100.0, "v corner");
  std::uint64_t built = 0, first = 0, second = 0;
  std::thread([&] {
    const std::uint64_t start = telemill::test::thread_allocations();
    const tmm::MeshStencil other(part.bodies, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0}, -100.0, "v corner");
    built = telemill::test::thread_allocations() - start;
    const std::uint64_t before = telemill::test::thread_allocations();
    (void)s.collides(MachinePoint(0.0, 0.0, 20.0));
    first = telemill::test::thread_allocations() - before;
    MachinePoint out;
    (void)other.nearest_free(MachinePoint(0.0, 0.0, 20.0), MachinePoint(0.5, 0.0, -5.0), out);
    (void)s.sweep_collides(MachinePoint(0.0, 0.0, 20.0), MachinePoint(0.5, 0.0, -5.0));
    second = telemill::test::thread_allocations() - before - first;
  }).join();
  EXPECT_GT(built, 0u);  // the counter sees this thread's allocations
  EXPECT_EQ(first, 1u);
  EXPECT_EQ(second, 0u);
}

// A real-time loop readies its thread first: the queries then allocate nothing.
TEST(MeshAlloc, PreparingAThreadTakesItsOneAllocation) {
  const auto part = tmm::testing::v_corner();
  const tmm::MeshStencil s(part.bodies, ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, -100.0, "v corner");
  const telemill::Stencil& as_stencil = s;
  std::uint64_t prepared = 0, queries = 0;
  std::thread([&] {
    const std::uint64_t before = telemill::test::thread_allocations();
    as_stencil.prepare_thread();
    prepared = telemill::test::thread_allocations() - before;
    (void)s.collides(MachinePoint(0.0, 0.0, 20.0));
    MachinePoint out;
    (void)s.nearest_free(MachinePoint(0.0, 0.0, 20.0), MachinePoint(0.5, 0.0, -5.0), out);
    queries = telemill::test::thread_allocations() - before - prepared;
  }).join();
  EXPECT_EQ(prepared, 1u);
  EXPECT_EQ(queries, 0u);
}
