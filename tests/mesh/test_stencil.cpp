// Mesh stencil queries and remediation on fixed parts.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "draw.hpp"
#include "stencil_tuning.hpp"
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

// Every node's slab holds its triangles, and is as thin as rounding allows
// where they are coplanar (the floor of the relief, the faces of a slab).
TEST(TriangleBvh, EveryNodeSlabHoldsItsTriangles) {
  const auto slab = tmm::heightfield_solid(-5, 5, -5, 5, 20, 20, 0.0, [](double, double) { return 4.0; });
  for (const auto& mesh : {tmm::testing::wavy_block(40), slab}) {
    const tmm::TriangleBvh bvh(tmm::triangles_of(mesh));
    const auto& nodes = bvh.nodes();
    const auto& tris = bvh.triangles();
    // Each node's triangles, from the leaves below it.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> range(nodes.size());
    for (std::size_t i = nodes.size(); i-- > 0;) {
      const auto& nd = nodes[i];
      if (nd.count > 0) {
        range[i] = {nd.first_or_right, nd.first_or_right + nd.count};
      } else {
        range[i] = {range[i + 1].first, range[nd.first_or_right].second};
      }
    }
    int thin = 0;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const auto& nd = nodes[i];
      ASSERT_NEAR(nd.n.norm(), 1.0, 1e-12);
      ASSERT_LE(nd.dmin, nd.dmax);
      bool coplanar = true;
      for (std::uint32_t k = range[i].first; k < range[i].second; ++k) {
        for (const Eigen::Vector3d* v : {&tris[k].a, &tris[k].b, &tris[k].c}) {
          ASSERT_GE(nd.n.dot(*v), nd.dmin - 1e-12) << "node " << i;
          ASSERT_LE(nd.n.dot(*v), nd.dmax + 1e-12) << "node " << i;
        }
        const Eigen::Vector3d tn = (tris[k].b - tris[k].a).cross(tris[k].c - tris[k].a).normalized();
        coplanar = coplanar && tn.dot(nd.n) > 1.0 - 1e-12;
      }
      if (coplanar) {
        EXPECT_LT(nd.dmax - nd.dmin, 1e-9) << "node " << i;
        ++thin;
      }
    }
    EXPECT_GT(thin, 0) << mesh.size() << " triangles";
  }
}

// Each triangle's stored plane is its unit normal, with its vertices between
// dmin and dmax, kept in the order the index reorders the triangles into;
// a triangle of no area gets the zero plane, which no plane cull rejects.
TEST(TriangleBvh, EachTriangleKeepsItsOwnPlane) {
  const tmm::TriangleBvh bvh(tmm::triangles_of(tmm::testing::wavy_block(40)));
  ASSERT_FALSE(bvh.triangles().empty());
  for (const tmm::Triangle& t : bvh.triangles()) {
    const tmm::TrianglePlane& p = bvh.plane_of(t);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
    ASSERT_GT(p.n.dot(n), 1.0 - 1e-12);
    for (const Eigen::Vector3d* v : {&t.a, &t.b, &t.c}) {
      ASSERT_GE(p.n.dot(*v), p.dmin);
      ASSERT_LE(p.n.dot(*v), p.dmax);
    }
    ASSERT_LT(p.dmax - p.dmin, 1e-12);
  }
  const Eigen::Vector3d q(1.0, 2.0, 3.0);
  const tmm::TrianglePlane flat(tmm::Triangle{q, q, Eigen::Vector3d(2.0, 4.0, 6.0)});
  EXPECT_EQ(flat.n, Eigen::Vector3d::Zero());
  EXPECT_EQ(flat.dmin, 0.0);
  EXPECT_EQ(flat.dmax, 0.0);
}

namespace {

// The queries both tests below make: on four parts, for three tools, 150
// starts a part (on the surface above a random point, bisected on
// collides(), or the point itself) and four moves from each, of 1e-4 to
// 3 mm. `each` gets the tool, a stencil with the tuning `a` and one with
// `b`, and the move.
template <typename Each>
void for_each_query(const tmm::StencilTuning& a, const tmm::StencilTuning& b, Each&& each) {
  std::vector<tmm::testing::TestPart> parts{tmm::testing::thin_wall(), tmm::testing::deep_pocket(),
                                            tmm::testing::v_corner()};
  parts.push_back({"relief", {tmm::testing::wavy_block(60, 20.0)}, {-8, -8, 3}, {8, 8, 12}});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  for (const auto& part : parts) {
    for (const ToolShape tool : {ball(), flat(), ToolShape{ToolKind::bull_nose, 1.5, 0.5, 25.0}}) {
      const auto tuned_a = tmm::make_tuned_stencil(part.bodies, tool, -100.0, part.name, a);
      const tmm::MeshStencil& with_a = *tuned_a;
      const auto tuned_b = tmm::make_tuned_stencil(part.bodies, tool, -100.0, part.name, b);
      const tmm::MeshStencil& with_b = *tuned_b;
      for (int k = 0; k < 150; ++k) {
        const Eigen::Vector3d p = part.lo + telemill::testing::draw3(u01, rng).cwiseProduct(part.hi - part.lo);
        double lo = p.z() - 8.0, hi = p.z() + 8.0;
        if (with_a.collides(MachinePoint(p.x(), p.y(), lo)) && !with_a.collides(MachinePoint(p.x(), p.y(), hi))) {
          for (int it = 0; it < 40; ++it) {
            const double z = 0.5 * (lo + hi);
            (with_a.collides(MachinePoint(p.x(), p.y(), z)) ? lo : hi) = z;
          }
        }
        const MachinePoint from(p.x(), p.y(), hi + 1e-5 * u01(rng));
        for (const double len : {1e-4, 0.05, 0.6, 3.0}) {
          const MachinePoint to(Eigen::Vector3d(from.v + len * telemill::testing::draw3(g, rng).normalized()));
          each(part.name, tool, with_a, with_b, from, to);
          if (::testing::Test::HasFatalFailure()) return;
        }
      }
    }
  }
}

// The same queries with the tuning `on` (by default all of it) and with
// the tuning `off` give the same results, bit for bit, for every tool.
void expect_same_answers(const tmm::StencilTuning& off, const tmm::StencilTuning& on = {}) {
  int compared = 0, slid = 0;
  for_each_query(on, off,
                 [&](const std::string& name, const ToolShape&, const tmm::MeshStencil& with,
                     const tmm::MeshStencil& without, const MachinePoint& from, const MachinePoint& to) {
                   ASSERT_EQ(with.collides(to), without.collides(to)) << name;
                   ASSERT_EQ(with.sweep_collides(from, to), without.sweep_collides(from, to)) << name;
                   if (with.collides(from)) return;
                   MachinePoint a, b;
                   const Status sa = with.nearest_free(from, to, a), sb = without.nearest_free(from, to, b);
                   ASSERT_EQ(sa, sb) << name;
                   ASSERT_EQ(a.v, b.v) << name << " from " << from.v.transpose() << " to " << to.v.transpose();
                   slid += a.v != to.v;
                   ++compared;
                 });
  EXPECT_GT(compared, 5000);
  EXPECT_GT(slid, 1000) << "too few searches met the parts";
}

}  // namespace

// The plane culls (node slabs, triangle planes, the search's contact
// normals) change no answer. Only the cost differs.
TEST(MeshStencil, PlaneCullsChangeNoAnswer) {
  tmm::StencilTuning off;
  off.plane_culls = false;
  expect_same_answers(off);
}

// Nor do the local sets: a query answered from the leaves one walk gathered
// before meets what a walk of the whole index meets, only in another order,
// and the first-contact search does not depend on the order (ties go to the
// first triangle in the index, and the search narrows by the farthest an
// advancement can end short of its contact).
TEST(MeshStencil, LocalSetsChangeNoAnswer) {
  tmm::StencilTuning off;
  off.local_sets = false;
  expect_same_answers(off);
}

// Nor do the warm directions: a boolean GJK test that first tries the plane
// of the last direction found for its triangle is settled by it only where
// every run would give the same answer, and otherwise runs as it would
// without one.
TEST(MeshStencil, WarmDirectionsChangeNoAnswer) {
  tmm::StencilTuning off;
  off.warm_directions = false;
  expect_same_answers(off);
}

// Nor do the recent hits: a boolean swept query settled by a recent hit
// takes only a triangle the tool meets by far more than GJK's error, which
// its walk would reach and call met too.
TEST(MeshStencil, RecentHitsChangeNoAnswer) {
  tmm::StencilTuning off;
  off.recent_hits = false;
  expect_same_answers(off);
}

// Nor do the near lifts: lowering the end of a lifted straight move by dh
// moves every point of it by at most dh, so what any lower lift meets comes
// within the lift (and GJK's error) of the tool on the highest move tried,
// and the triangles gathered for that one get the same tests as a walk's.
TEST(MeshStencil, NearLiftsChangeNoAnswer) {
  tmm::StencilTuning off;
  off.near_lifts = false;
  expect_same_answers(off);
}

// The local sets, the warm directions and the recent hits are per thread:
// two threads asking the same questions of one stencil at once get, bit for
// bit, what one thread alone gets (each starts with no set, no directions and
// no hits, so each walks the same sets and tries the same directions and
// triangles in the same order).
TEST(MeshStencil, QueriesFromTwoThreadsAtOnceGetOneThreadsAnswers) {
  const auto part = tmm::testing::v_corner();
  const tmm::MeshStencil s(part.bodies, flat(), -100.0, part.name);
  auto run = [&](std::vector<double>& out) {
    std::mt19937 rng(31);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::normal_distribution<double> g(0.0, 1.0);
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3d p = part.lo + telemill::testing::draw3(u01, rng).cwiseProduct(part.hi - part.lo);
      // On the surface above p, as close as collides() allows.
      double lo = p.z() - 8.0, hi = p.z() + 8.0;
      for (int it = 0; it < 40; ++it) {
        const double z = 0.5 * (lo + hi);
        (s.collides(MachinePoint(p.x(), p.y(), z)) ? lo : hi) = z;
      }
      const MachinePoint from(p.x(), p.y(), hi);
      const MachinePoint to(Eigen::Vector3d(from.v + 0.05 * telemill::testing::draw3(g, rng)));
      out.push_back(s.collides(from));
      out.push_back(s.sweep_collides(from, to));
      MachinePoint q(0.0, 0.0, 0.0);
      out.push_back(static_cast<double>(s.nearest_free(from, to, q)));
      for (int i = 0; i < 3; ++i) out.push_back(q.v[i]);
    }
  };
  std::vector<double> alone, first, second;
  std::thread(run, std::ref(alone)).join();
  std::thread a(run, std::ref(first)), b(run, std::ref(second));
  a.join();
  b.join();
  ASSERT_EQ(alone.size(), 2400u);
  int searches_met = 0;
  for (std::size_t i = 0; i < alone.size(); i += 6) searches_met += alone[i] == 0.0 && alone[i + 1] != 0.0;
  EXPECT_GT(searches_met, 100) << "too few free starts met the part";
  EXPECT_EQ(first, alone);
  EXPECT_EQ(second, alone);
}

// A sweep judged free is free all along: every point of it passes
// collides(). The braking guard relies on this (a braking step lands inside
// a sweep an earlier step verified), and the swept test's shortcut for a
// start that touches a face within rounding and leaves it (a tool with a
// margin, leaving along the separation) must keep it. The starts here touch
// the parts as closely as collides() allows, and the moves leave, slide
// along and enter the surface.
TEST(MeshStencil, ASweepJudgedFreeIsFreeAllAlongIt) {
  const std::vector<tmm::testing::TestPart> parts{tmm::testing::thin_wall(), tmm::testing::deep_pocket(),
                                                  tmm::testing::v_corner()};
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  int free_sweeps = 0, touching = 0;
  for (const auto& part : parts) {
    for (const ToolShape tool : {ball(), flat(), ToolShape{ToolKind::bull_nose, 1.5, 0.5, 25.0}}) {
      const tmm::MeshStencil s(part.bodies, tool, -100.0, part.name);
      for (int k = 0; k < 1000; ++k) {
        // Bisected on collides() along a random line through the part's box:
        // free, and as close to the surface as rounding allows.
        const Eigen::Vector3d p = part.lo + telemill::testing::draw3(u01, rng).cwiseProduct(part.hi - part.lo);
        const Eigen::Vector3d dir = telemill::testing::draw3(g, rng).normalized();
        Eigen::Vector3d in = p, out = p + 12.0 * dir;
        if (!s.collides(MachinePoint(in)) || s.collides(MachinePoint(out))) continue;
        for (int it = 0; it < 60; ++it) {
          const Eigen::Vector3d mid = 0.5 * (in + out);
          (s.collides(MachinePoint(mid)) ? in : out) = mid;
        }
        const MachinePoint from(out);
        ++touching;
        for (const double len : {1e-3, 0.02, 0.3}) {
          const MachinePoint to(Eigen::Vector3d(from.v + len * telemill::testing::draw3(g, rng).normalized()));
          if (s.sweep_collides(from, to)) continue;
          ++free_sweeps;
          for (int j = 1; j <= 32; ++j) {
            const MachinePoint q(Eigen::Vector3d(from.v + (j / 32.0) * (to.v - from.v)));
            ASSERT_FALSE(s.collides(q)) << part.name << " from " << from.v.transpose() << " to " << to.v.transpose()
                                        << " at " << j << "/32";
          }
        }
      }
    }
  }
  EXPECT_GT(touching, 1000);
  EXPECT_GT(free_sweeps, 1500);
}

// A flat end mill's tests decided in the plane (cylinder_within) instead of
// by GJK. The two may part only where a test's distance lies within GJK's
// error of its threshold (1e-9 mm, or some 1e-7 on a rim or a flat swept
// hull), where the plane's answer is the exact one; none of these queries
// comes that near, and the answers agree bit for bit. The tests of
// cylinder_within itself are in test_cylinder.cpp.
TEST(MeshStencil, ExactCylindersChangeNoAnswerOnTheseQueries) {
  tmm::StencilTuning off;
  off.exact_cylinders = false;
  off.exact_distances = false;
  tmm::StencilTuning gjk_distances;
  gjk_distances.exact_distances = false;
  expect_same_answers(off, gjk_distances);
}

// A flat end mill's advancement distances in closed form instead of by
// GJK: a stop lands where GJK's landed only to within GJK's error, and a
// search's later passes may part from there (a lift that clears or not, a
// contact kept or dropped), so some answers differ. Each is free (its end
// clear of the part and the move there too), most agree to 1e-6 mm, those
// that differ are on the whole no farther from the target, and for the
// other tools nothing changes, bit for bit.
TEST(MeshStencil, ExactDistancesKeepAFlatEndMillsAnswersFreeAndAsNear) {
  tmm::StencilTuning gjk;
  gjk.exact_distances = false;
  int compared = 0, slid = 0, apart = 0;
  double nearer_mm = 0.0;  // over the answers apart: how much nearer the target the exact ones are
  for_each_query({}, gjk,
                 [&](const std::string& name, const ToolShape& tool, const tmm::MeshStencil& exact,
                     const tmm::MeshStencil& by_gjk, const MachinePoint& from, const MachinePoint& to) {
                   if (exact.collides(from)) return;
                   MachinePoint a, b;
                   const Status sa = exact.nearest_free(from, to, a), sb = by_gjk.nearest_free(from, to, b);
                   ASSERT_EQ(sa, sb) << name;
                   if (tool.kind != ToolKind::flat) {
                     ASSERT_EQ(a.v, b.v) << name;
                     return;
                   }
                   ASSERT_FALSE(exact.collides(a)) << name;
                   ASSERT_FALSE(exact.sweep_collides(from, a)) << name;
                   if ((a.v - b.v).norm() > 1e-6) {
                     ++apart;
                     nearer_mm += (b.v - to.v).norm() - (a.v - to.v).norm();
                   }
                   slid += a.v != to.v;
                   ++compared;
                 });
  std::printf(
      "flat end mill: %d of %d answers (%d slid) more than 1e-6 mm from GJK's, together %.3g mm nearer the target\n",
      apart, compared, slid, nearer_mm);
  EXPECT_GT(compared, 1500);
  EXPECT_GT(slid, 300);
  EXPECT_LT(apart, compared / 10);
  EXPECT_GE(nearer_mm, 0.0);
}
