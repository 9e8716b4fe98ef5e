// The part guard's checks and the inbox that runs them do not allocate,
// while FCL's own fcl::collide does on every call (the reason the guard
// runs FCL's traversal itself): the counting allocator watches both. Also
// pinned here: the FCL behaviour the guard's own traversal relies on.

#include <fcl/fcl.h>
#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "draw.hpp"
#include "guard_support.hpp"
#include "telemill/machine_site/analytic_part_guard.hpp"
#include "telemill/machine_site/fcl_part_guard.hpp"
#include "telemill/machine_site/guarded_inbox.hpp"
#include "telemill/mesh/shapes.hpp"

namespace telemill::machine_site::test {
namespace {

mesh::TriangleMesh relief() {
  return mesh::heightfield_solid(-20, 20, -20, 20, 50, 50, -5.0,
                                 [](double x, double y) { return 0.8 * std::sin(0.4 * x) * std::cos(0.3 * y); });
}

TEST(GuardAlloc, ChecksDoNotAllocate) {
  const auto part = relief();
  for (const ToolShape tool : {ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0},
                               ToolShape{ToolKind::bull_nose, 1.5, 0.5, 30.0}}) {
    FclPartGuard g({part}, tool, -100.0, "relief");
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int hits = 0, frees = 0;
    const std::uint64_t before = telemill::test::thread_allocations();
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3d r = telemill::testing::draw3(u, rng);
      const MachinePoint a(15 * r.x(), 15 * r.y(), 1.0 + 1.5 * r.z());
      const MachinePoint b(Eigen::Vector3d(a.v + Eigen::Vector3d(0.3 * r.y(), 0.3 * r.z(), -0.4)));
      const bool hit = g.check_move(a, b).enters();
      hits += hit;
      frees += !hit;
      if (k % 20 == 0) hits += g.check_point(a).enters();  // the winding count too
    }
    const std::uint64_t during = telemill::test::thread_allocations() - before;
    EXPECT_EQ(during, 0u) << "tool kind " << static_cast<int>(tool.kind);
    EXPECT_GT(hits, 50);
    EXPECT_GT(frees, 50);
  }
}

TEST(GuardAlloc, AnalyticChecksAndTheInboxDoNotAllocate) {
  const MachineProfile p = sherline();
  Harness h(p);
  const auto stream = descent_into_bump(p, 1.0, 0.6, 3.0, 6.0);
  h.enable_and_home(stream.front().sp.p_M);
  AnalyticPartGuard guard(analytic_scene_info("bump-ball", p));
  GuardedInbox in(h.core(), guard, p);
  const std::uint64_t before = telemill::test::thread_allocations();
  for (const TimedSetpoint& t : stream) in.on_setpoint(t.sp, h.now());
  GuardRefusal r;
  while (in.pop_refusal(r)) {
  }
  const std::uint64_t during = telemill::test::thread_allocations() - before;
  EXPECT_EQ(during, 0u);
  EXPECT_GT(in.counts().refused, 0u) << "the refusal path ran too";
  EXPECT_GT(in.counts().passed, 30u);
}

// Pinned: FCL 0.7.0's fcl::collide of a shape against a BVHModel<OBBRSS>
// allocates on every call, with either solver (the shape's OBBRSS is fitted
// through std::vector; libccd allocates its objects per triangle). If an
// FCL upgrade stops doing so, the guard could call it directly.
TEST(GuardAlloc, FclCollideAllocatesOnEveryCall) {
  const auto part = relief();
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v(part.vertices.begin(), part.vertices.end());
  std::vector<fcl::Triangle> t;
  for (const auto& tri : part.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
  model->beginModel();
  model->addSubModel(v, t);
  model->endModel();
  fcl::CollisionObjectd mesh_obj(model);
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = fcl::Vector3d(0.0, 0.0, 30.0);  // far above: no triangle reached
  fcl::CollisionObjectd cap(std::make_shared<fcl::Capsuled>(1.5, 20.0), tf);
  for (auto solver : {fcl::GST_LIBCCD, fcl::GST_INDEP}) {
    fcl::CollisionRequestd req;
    req.gjk_solver_type = solver;
    fcl::CollisionResultd res;
    fcl::collide(&mesh_obj, &cap, req, res);  // the function table is built once
    const std::uint64_t before = telemill::test::thread_allocations();
    res.clear();
    fcl::collide(&mesh_obj, &cap, req, res);
    EXPECT_GT(telemill::test::thread_allocations() - before, 0u) << "solver " << solver;
  }
}

// Pinned: the OBBRSS overlap test FCL's mesh-shape traversal runs reads
// only the OBB half; the guard fills only that half of its shape's box.
TEST(GuardFcl, ObbrssOverlapReadsOnlyTheObb) {
  fcl::OBBRSSd a, b;
  for (fcl::OBBRSSd* v : {&a, &b}) {
    v->obb.axis.setIdentity();
    v->obb.extent = fcl::Vector3d(1.0, 1.0, 1.0);
    v->rss.axis.setIdentity();
    v->rss.l[0] = v->rss.l[1] = 1.0;
    v->rss.r = 1.0;
  }
  a.obb.To = fcl::Vector3d(0, 0, 0);
  b.obb.To = fcl::Vector3d(1.5, 0, 0);  // the boxes overlap
  a.rss.To = fcl::Vector3d(0, 0, 0);
  b.rss.To = fcl::Vector3d(100.0, 0, 0);  // the swept spheres do not
  const fcl::Matrix3d R = fcl::Matrix3d::Identity();
  const fcl::Vector3d T = fcl::Vector3d::Zero();
  EXPECT_TRUE(fcl::overlap(R, T, a, b));
  b.obb.To = fcl::Vector3d(100.0, 0, 0);  // now the boxes are apart
  b.rss.To = fcl::Vector3d(0.5, 0, 0);    // and the spheres meet
  EXPECT_FALSE(fcl::overlap(R, T, a, b));
}

}  // namespace
}  // namespace telemill::machine_site::test
