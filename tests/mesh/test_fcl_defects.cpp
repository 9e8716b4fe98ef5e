// FCL 0.7.0 (Debian 12) behaviour the mesh design works around. Each test
// asserts today's (defective) behaviour, so an FCL upgrade that changes it
// fails here and the workaround can be revisited. The mesh stencil itself
// never calls FCL in the analysis loop; FCL is the independent baseline of
// the benchmarks and the cross-check below.
#include <fcl/fcl.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "draw.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "telemill/mesh/scene_file.hpp"
#include "telemill/mesh/shapes.hpp"

namespace tmm = telemill::mesh;

namespace {

using Model = fcl::BVHModel<fcl::OBBRSSd>;

double surface(double x, double y) {
  return 0.3 * std::sin(x) * std::cos(y);
}

std::shared_ptr<Model> fcl_model(const tmm::TriangleMesh& m) {
  auto model = std::make_shared<Model>();
  std::vector<fcl::Vector3d> v(m.vertices.begin(), m.vertices.end());
  std::vector<fcl::Triangle> t;
  for (const auto& tri : m.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
  model->beginModel();
  model->addSubModel(v, t);
  model->endModel();
  return model;
}

// A 20 x 20 x 4 box, top face at z = 0.
tmm::TriangleMesh slab() {
  return tmm::box_mesh({-10, -10, -4}, {10, 10, 0});
}

// A finely faceted wavy top (3200 triangles on top), where FCL's depth
// queries go wrong.
tmm::TriangleMesh wavy() {
  return tmm::heightfield_solid(-10, 10, -10, 10, 40, 40, -4, [](double x, double y) { return surface(x, y); });
}

fcl::Transform3d at(double x, double y, double z) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = fcl::Vector3d(x, y, z);
  return tf;
}

}  // namespace

TEST(FclDefects, SphereNearestPointComesBackInTheSpheresFrame) {
  auto model = fcl_model(slab());
  fcl::CollisionObjectd mesh(model), ball(std::make_shared<fcl::Sphered>(1.0), at(2.0, 3.0, 5.0));
  fcl::DistanceRequestd req(true);
  fcl::DistanceResultd res;
  const double d = fcl::distance(&ball, &mesh, req, res);
  EXPECT_NEAR(d, 4.0, 1e-6);  // the distance itself is right
  // The world point on the sphere is (2, 3, 4); FCL reports its local (0, 0, -1).
  const fcl::Vector3d local(0, 0, -1), world(2, 3, 4);
  const bool local_seen =
      (res.nearest_points[0] - local).norm() < 1e-6 || (res.nearest_points[1] - local).norm() < 1e-6;
  const bool world_seen =
      (res.nearest_points[0] - world).norm() < 1e-6 || (res.nearest_points[1] - world).norm() < 1e-6;
  EXPECT_TRUE(local_seen);
  EXPECT_FALSE(world_seen);
}

TEST(FclDefects, DistanceReportsTheObjectsSwapped) {
  auto model = fcl_model(slab());
  fcl::CollisionObjectd mesh(model), ball(std::make_shared<fcl::Sphered>(1.0), at(0.0, 0.0, 5.0));
  fcl::DistanceRequestd req(true);
  fcl::DistanceResultd res;
  fcl::distance(&ball, &mesh, req, res);
  // Asked as distance(ball, mesh); the result says o1 is the mesh.
  EXPECT_EQ(res.o1, model.get());
  EXPECT_NEAR(res.nearest_points[0].z(), 0.0, 1e-9);  // and point 0 lies on the mesh
}

TEST(FclDefects, PenetratingShapesGetNoDepth) {
  auto model = fcl_model(wavy());
  fcl::CollisionObjectd mesh(model);
  const double s0 = surface(0.3, 0.2);
  auto at_surface = [&](double above) { return at(0.3, 0.2, s0 + above); };
  for (auto solver : {fcl::GST_LIBCCD, fcl::GST_INDEP}) {
    fcl::DistanceRequestd req(true);
    req.gjk_solver_type = solver;
    // Capsule (r 1.5, lz 4) and cylinder 0.05 mm into the surface: -1.
    fcl::CollisionObjectd cap(std::make_shared<fcl::Capsuled>(1.5, 4.0), at_surface(1.5 + 2.0 - 0.05));
    fcl::CollisionObjectd cyl(std::make_shared<fcl::Cylinderd>(1.5, 4.0), at_surface(2.0 - 0.05));
    fcl::DistanceResultd r1, r2, r3;
    EXPECT_EQ(fcl::distance(&cap, &mesh, req, r1), -1.0);
    EXPECT_EQ(fcl::distance(&cyl, &mesh, req, r2), -1.0);
    // A sphere 0.05 mm in: an uninitialised value, not -0.05 (seen: denormals).
    fcl::CollisionObjectd ball(std::make_shared<fcl::Sphered>(1.5), at_surface(1.5 - 0.05));
    const double d = fcl::distance(&ball, &mesh, req, r3);
    EXPECT_FALSE(std::abs(d + 0.05) < 1e-3) << d;
  }
}

TEST(FclDefects, PenetrationDepthFromLibccdIsWrong) {
  auto model = fcl_model(wavy());
  fcl::CollisionObjectd mesh(model);
  const double s0 = surface(0.3, 0.2);
  // Capsule and cylinder 0.05 mm into the surface (seen: 0.082 and 0.126).
  fcl::CollisionObjectd cap(std::make_shared<fcl::Capsuled>(1.5, 4.0), at(0.3, 0.2, s0 + 1.5 + 2.0 - 0.05));
  fcl::CollisionObjectd cyl(std::make_shared<fcl::Cylinderd>(1.5, 4.0), at(0.3, 0.2, s0 + 2.0 - 0.05));
  for (auto* tool : {&cap, &cyl}) {
    fcl::CollisionRequestd req(8, true);
    req.gjk_solver_type = fcl::GST_LIBCCD;
    fcl::CollisionResultd res;
    ASSERT_GT(fcl::collide(tool, &mesh, req, res), 0u);
    double deepest = 0.0;
    for (std::size_t i = 0; i < res.numContacts(); ++i) {
      deepest = std::max(deepest, res.getContact(i).penetration_depth);
    }
    EXPECT_GT(std::abs(deepest - 0.05), 0.01) << "depth " << deepest << " (true 0.05): libccd fixed?";
  }
}

TEST(FclDefects, SignedDistanceAbortsTheProcess) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  auto model = fcl_model(wavy());
  fcl::CollisionObjectd mesh(model);
  // A capsule clear of the surface, GST_INDEP, signed distance on: the
  // library's own assertion (compiled in, NDEBUG does not help) aborts. A
  // death test runs it in a child process, so this binary survives.
  fcl::CollisionObjectd cap(std::make_shared<fcl::Capsuled>(1.5, 4.0), at(0.3, 0.2, 3.0));
  fcl::DistanceRequestd req(true, true);
  req.gjk_solver_type = fcl::GST_INDEP;
  EXPECT_DEATH(
      {
        fcl::DistanceResultd res;
        fcl::distance(&cap, &mesh, req, res);
      },
      "");
}

// FCL's boolean collide is sound, so it cross-checks our exact predicate on
// random poses (away from touching, where both may round either way).
TEST(FclCrossCheck, CollidesAgreesWithFclOnRandomPoses) {
  const auto body = tmm::uv_sphere({0, 0, 0}, 5.0, 24, 48);
  auto model = fcl_model(body);
  fcl::CollisionObjectd mesh(model);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-9.0, 9.0);
  const double r = 1.5, len = 12.0;
  int hits = 0;
  for (const telemill::ToolKind kind : {telemill::ToolKind::ball, telemill::ToolKind::flat}) {
    const tmm::MeshStencil s({body}, telemill::ToolShape{kind, r, 0.0, len}, -100.0, "sphere");
    // The same tool as FCL shapes: capsule (segment from tip + r to tip + len, radius r) or cylinder.
    std::shared_ptr<fcl::CollisionGeometryd> shape;
    double centre_above_tip = 0.0;
    if (kind == telemill::ToolKind::ball) {
      shape = std::make_shared<fcl::Capsuled>(r, len - r);
      centre_above_tip = r + 0.5 * (len - r);
    } else {
      shape = std::make_shared<fcl::Cylinderd>(r, len);
      centre_above_tip = 0.5 * len;
    }
    for (int i = 0; i < 400; ++i) {
      const telemill::MachinePoint p(
          Eigen::Vector3d(telemill::testing::draw3(u, rng) - Eigen::Vector3d(0.0, 0.0, 4.0)));
      if (s.clearance_mm(p, 1.0) < 1e-3 && !s.collides(p)) continue;  // too near touching to compare
      fcl::CollisionObjectd tool(shape, at(p.x(), p.y(), p.z() + centre_above_tip));
      fcl::CollisionRequestd req;
      fcl::CollisionResultd res;
      const bool fcl_hit = fcl::collide(&tool, &mesh, req, res) > 0;
      const bool inside = s.inside_solid(p.v);  // FCL sees surfaces only
      if (inside) continue;
      EXPECT_EQ(s.collides(p), fcl_hit) << "pose " << p.v.transpose();
      hits += fcl_hit;
    }
  }
  EXPECT_GT(hits, 50);
}
