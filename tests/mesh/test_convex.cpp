// GJK distance between the tool core and triangles, against brute force.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "draw.hpp"
#include "telemill/mesh/convex.hpp"

namespace tmm = telemill::mesh;

namespace {

// Brute-force distance: dense sampling of both sets refined by the
// closest-point projections is too slow; instead sample the core densely and
// use the exact point-triangle distance (Ericson's region test), which is a
// different algorithm from GJK.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

double brute_distance(const tmm::ToolCore& core, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c) {
  double best = 1e300;
  const int nz = 60, nr = core.a > 0 ? 12 : 1, nphi = core.a > 0 ? 90 : 1;
  for (int iz = 0; iz <= nz; ++iz) {
    const double z = core.z0 + (core.z1 - core.z0) * iz / nz;
    for (int ir = 0; ir <= nr; ++ir) {
      const double rr = core.a * ir / nr;
      for (int ip = 0; ip < nphi; ++ip) {
        const double ph = 2 * M_PI * ip / nphi;
        const Eigen::Vector3d p(core.axis_xy.x() + rr * std::cos(ph), core.axis_xy.y() + rr * std::sin(ph), z);
        best = std::min(best, (closest_on_triangle(p, a, b, c) - p).norm());
      }
    }
  }
  return best;
}

// Distance from a point to the core (a solid cylinder or a segment).
double point_core(const tmm::ToolCore& c, const Eigen::Vector3d& p) {
  const double rad = std::max(0.0, std::hypot(p.x() - c.axis_xy.x(), p.y() - c.axis_xy.y()) - c.a);
  const double vz = std::max({0.0, c.z0 - p.z(), p.z() - c.z1});
  return std::hypot(rad, vz);
}
// A triangle with its corners drawn from u in each coordinate.
template <typename Rng>
tmm::PointHull random_triangle(Rng& rng, std::uniform_real_distribution<double>& u) {
  tmm::PointHull h;
  h.n = 3;
  for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = telemill::testing::draw3(u, rng);
  return h;
}

// A random core, a segment or a cylinder, up to 3 mm tall; the margin is
// left to the test.
template <typename Rng>
tmm::ToolCore random_core(Rng& rng, std::uniform_real_distribution<double>& u,
                          std::uniform_real_distribution<double>& r01, bool cylinder) {
  tmm::ToolCore core;
  core.axis_xy = telemill::testing::draw2(u, rng);
  core.z0 = u(rng);
  core.z1 = core.z0 + 3.0 * r01(rng);
  core.a = cylinder ? 2.0 * r01(rng) : 0.0;
  return core;
}

// A cylinder core whose radius is at least 0.01 mm.
template <typename Rng>
tmm::ToolCore random_cylinder(Rng& rng, std::uniform_real_distribution<double>& u,
                              std::uniform_real_distribution<double>& r01) {
  tmm::ToolCore core = random_core(rng, u, r01, true);
  core.a += 0.01;
  return core;
}

}  // namespace

TEST(Convex, SegmentCoreMatchesPointTriangleDistance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 300; ++i) {
    tmm::ToolCore core{{u(rng), u(rng)}, 0.0, 0.0, 0.0, 0.0};
    core.z0 = u(rng);
    core.z1 = core.z0 + std::abs(u(rng));
    const tmm::PointHull h = random_triangle(rng, u);
    const auto g = tmm::gjk_distance(core, h);
    const double ref = brute_distance(core, h.p[0], h.p[1], h.p[2]);
    // The sampled reference is an upper bound, close to the truth.
    EXPECT_LE(g.distance, ref + 1e-9) << i;
    EXPECT_GE(g.distance, ref - 0.06) << i;
    if (g.distance > 1e-6) {
      EXPECT_NEAR((g.on_core - g.on_hull).norm(), g.distance, 1e-7);
    }
  }
}

TEST(Convex, CylinderCoreMatchesSampledDistance) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 150; ++i) {
    tmm::ToolCore core{{u(rng), u(rng)}, 0.0, 0.0, 0.5 + std::abs(u(rng)) / 3.0, 0.0};
    core.z0 = u(rng);
    core.z1 = core.z0 + 0.5 + std::abs(u(rng));
    tmm::PointHull h;
    h.n = 3;
    for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = telemill::testing::draw3(u, rng) * 2.0;
    const auto g = tmm::gjk_distance(core, h);
    const double ref = brute_distance(core, h.p[0], h.p[1], h.p[2]);
    EXPECT_LE(g.distance, ref + 1e-9) << i;
    EXPECT_GE(g.distance, ref - 0.08) << i;
  }
}

TEST(Convex, TouchingAndPiercing) {
  tmm::ToolCore flat{{0.0, 0.0}, 1.0, 5.0, 1.0, 0.0};
  tmm::PointHull h;
  h.n = 3;
  h.p = {Eigen::Vector3d(-5, -5, 0.5), Eigen::Vector3d(5, -5, 0.5), Eigen::Vector3d(0, 5, 0.5), {}, {}, {}};
  EXPECT_NEAR(tmm::gjk_distance(flat, h).distance, 0.5, 1e-9);
  for (auto& p : h.p) p.z() = 1.0;
  EXPECT_NEAR(tmm::gjk_distance(flat, h).distance, 0.0, 1e-9);
  for (auto& p : h.p) p.z() = 3.0;
  EXPECT_EQ(tmm::gjk_distance(flat, h).distance, 0.0);
  // A vertical triangle beside the cylinder, 0.25 from its side.
  h.p = {Eigen::Vector3d(1.25, -1, 0), Eigen::Vector3d(1.25, 1, 0), Eigen::Vector3d(1.25, 0, 9), {}, {}, {}};
  EXPECT_NEAR(tmm::gjk_distance(flat, h).distance, 0.25, 1e-8);
}

// The Voronoi-region solver finds the closest point of random simplices:
// never farther than the subset search (which only tries faces with the
// newest vertex, as GJK needs), the same point whenever the face it finds has
// that vertex, and weights that rebuild the point. Flat simplices are
// refused (the caller then uses the subset search).
TEST(Convex, RegionSolverMatchesSubsetSearch) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  int compared = 0, refused = 0, with_newest = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    const int n = 2 + trial % 3;
    std::array<Eigen::Vector3d, 4> w, a, b;
    for (std::size_t i = 0; i < 4; ++i) w[i] = a[i] = b[i] = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      w[static_cast<std::size_t>(i)] = telemill::testing::draw3(u, rng);
      a[static_cast<std::size_t>(i)] = Eigen::Vector3d::Constant(i);
    }
    if (trial % 17 == 0 && n >= 3) w[2] = 0.5 * (w[0] + w[1]);  // flat on purpose
    auto w1 = w, a1 = a, b1 = b, w2 = w, a2 = a, b2 = b;
    int n1 = n, n2 = n;
    Eigen::Vector3d v1, v2;
    std::array<double, 4> l1{}, l2{};
    if (!tmm::detail::closest_on_simplex_regions(w1, a1, b1, n1, v1, l1)) {
      ++refused;
      continue;
    }
    ASSERT_TRUE(tmm::detail::closest_on_simplex(w2, a2, b2, n2, v2, l2));
    ++compared;
    if (n1 == 4) {  // origin inside the tetrahedron: the subset search keeps all four too
      EXPECT_EQ(n2, 4) << "trial " << trial;
      continue;
    }
    ASSERT_LE(v1.norm(), v2.norm() + 1e-9) << "trial " << trial << " n " << n;
    bool has_newest = false;
    for (int i = 0; i < n1; ++i) has_newest = has_newest || a1[static_cast<std::size_t>(i)].x() == n - 1;
    if (has_newest) {
      ASSERT_NEAR((v1 - v2).norm(), 0.0, 1e-9) << "trial " << trial << " n " << n;
      ++with_newest;
    }
    // The weights rebuild the point from the kept vertices.
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    double sum = 0.0;
    for (int i = 0; i < n1; ++i) {
      x += l1[static_cast<std::size_t>(i)] * w1[static_cast<std::size_t>(i)];
      sum += l1[static_cast<std::size_t>(i)];
      EXPECT_GE(l1[static_cast<std::size_t>(i)], -1e-12);
    }
    EXPECT_NEAR(sum, 1.0, 1e-9);
    EXPECT_NEAR((x - v1).norm(), 0.0, 1e-9);
  }
  EXPECT_GT(compared, 190000);
  EXPECT_GT(with_newest, 100000);
  EXPECT_GT(refused, 0) << "the flat simplices were not refused";
}

// The stick bound that prunes swept queries is a lower bound on the true
// distance (sampled densely along the move), and a tight one: within the
// search's allowance for a cylinder, exact for a segment core. A bound that
// overshoots would skip a triangle the move really meets.
TEST(Convex, SweptBallBoundIsALowerBoundAndTight) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  double worst_over = -1e9, worst_slack_ball = 0.0, worst_slack_cyl = 0.0;
  for (int trial = 0; trial < 4000; ++trial) {
    tmm::ToolCore core = random_core(rng, u, r01, trial % 2 != 0);
    core.margin = trial % 2 == 0 ? 1.5 * r01(rng) : 0.0;
    const Eigen::Vector3d centre = telemill::testing::draw3(u, rng);
    const Eigen::Vector3d d = telemill::testing::draw3(u, rng) * (trial % 3 == 0 ? 0.05 : 1.0);
    const double rho = 0.1 * r01(rng);
    double sampled = 1e300;
    constexpr int kSamples = 20000;
    for (int k = 0; k <= kSamples; ++k) {
      const double t = static_cast<double>(k) / kSamples;
      sampled = std::min(sampled, tmm::point_core_distance(core, centre - t * d) - rho - core.margin);
    }
    const double bound = tmm::swept_ball_lower_bound(core, centre, d, rho);
    // Asked only whether it reaches a value, the bound may stop early, and
    // answers as the whole bound does, for values about the answer.
    for (const double enough : {bound - 1e-3, bound - 1e-12, bound, bound + 1e-12, bound + 1e-3, sampled}) {
      ASSERT_EQ(tmm::swept_ball_lower_bound(core, centre, d, rho, enough) >= enough, bound >= enough)
          << "trial " << trial << ", enough " << enough;
    }
    // The sampled minimum is within |d| / kSamples of the true one.
    const double sample_err = d.norm() / kSamples;
    worst_over = std::max(worst_over, bound - (sampled + sample_err));
    ASSERT_LE(bound, sampled + sample_err + 1e-12) << "trial " << trial << ": the bound overshoots";
    const double slack = sampled - bound;
    if (core.a == 0.0) {
      worst_slack_ball = std::max(worst_slack_ball, slack);
      ASSERT_LE(slack, sample_err + 1e-9) << "trial " << trial << ": the closed form is exact";
    } else {
      worst_slack_cyl = std::max(worst_slack_cyl, slack);
      ASSERT_LE(slack, 0.0082 * d.norm() + sample_err + 1e-12) << "trial " << trial;
    }
  }
  std::printf("stick bound: worst overshoot %.3g mm, worst slack %.3g mm (segment core), %.3g mm (cylinder)\n",
              worst_over, worst_slack_ball, worst_slack_cyl);
}

// The early-deciding comparison gives the converged comparison's answer, for
// thresholds just below, at and just above the distance, for segment and
// cylinder cores, triangles and swept (6-point) hulls, including hulls that
// touch or pierce the core.
TEST(Convex, DistanceBelowAgreesWithTheConvergedDistance) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  int cases = 0, near_cases = 0;
  for (int i = 0; i < 20000; ++i) {
    const bool cylinder = i % 2 == 1;
    tmm::ToolCore core{{u(rng), u(rng)}, u(rng), 0.0, cylinder ? 0.3 + std::abs(u(rng)) / 3.0 : 0.0, 0.0};
    core.z1 = core.z0 + 0.5 + std::abs(u(rng));
    tmm::PointHull h;
    h.n = i % 3 == 0 ? 6 : 3;
    for (int k = 0; k < 3; ++k) h.p[static_cast<std::size_t>(k)] = telemill::testing::draw3(u, rng) * 2.0;
    const Eigen::Vector3d move = telemill::testing::draw3(u, rng);
    for (int k = 3; k < h.n; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
    const double dist = tmm::gjk_distance(core, h).distance;
    for (const double thr :
         {dist * (1.0 - 1e-3), dist - 1e-6, dist + 1e-6, dist * (1.0 + 1e-3) + 1e-9, 0.5, 1.0, 2.0}) {
      if (!(thr > 0.0)) continue;
      ++cases;
      if (std::abs(thr - dist) < 1e-3) ++near_cases;
      ASSERT_EQ(tmm::gjk_distance_below(core, h, thr), dist < thr)
          << "case " << i << " distance " << dist << " threshold " << thr;
    }
  }
  EXPECT_GT(cases, 100000);
  EXPECT_GT(near_cases, 40000);
  // A non-positive threshold is never above a distance.
  tmm::ToolCore core{{0.0, 0.0}, 0.0, 1.0, 0.5, 0.0};
  tmm::PointHull h;
  h.n = 3;
  h.p[0] = Eigen::Vector3d(0, 0, 0.5);
  h.p[1] = Eigen::Vector3d(0.1, 0, 0.5);
  h.p[2] = Eigen::Vector3d(0, 0.1, 0.5);
  EXPECT_FALSE(tmm::gjk_distance_below(core, h, 0.0));
  EXPECT_TRUE(tmm::gjk_distance_below(core, h, 1e-12));
}

// A run started from a direction gives the cold run's answer, whatever the
// direction: the exact separation, the one a run left for the core a little
// away, or a random one; for thresholds around the distance, for segment and
// cylinder cores, triangles and swept hulls, touching and piercing ones
// included. Many of the near directions settle the question by their plane
// alone (the run hands the seed back unchanged then), or the test would
// not show that path.
TEST(Convex, SeededDistanceBelowAgreesWithTheColdOne) {
  std::mt19937 rng(37);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int cases = 0, settled_by_seed = 0;
  for (int i = 0; i < 20000; ++i) {
    tmm::ToolCore core = random_core(rng, u, r01, i % 2 == 1);
    tmm::PointHull h = random_triangle(rng, u);
    if (i % 3 == 0) {
      h.n = 6;
      const Eigen::Vector3d move = 0.5 * telemill::testing::draw3(u, rng);
      for (int k = 3; k < 6; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
    }
    const tmm::GjkResult exact = tmm::gjk_distance(core, h);
    // The direction a run leaves for the core moved by up to 0.05 mm.
    tmm::ToolCore moved = core;
    moved.axis_xy += 0.05 * telemill::testing::draw2(u, rng) / 3.0;
    Eigen::Vector3d left = Eigen::Vector3d::Zero();
    tmm::gjk_distance_below(moved, h, 10.0, &left);
    const double dist = exact.distance;
    for (const double thr : {dist * (1.0 - 1e-3), dist - 1e-6, dist + 1e-6, dist * 0.5, dist * 2.0 + 1e-9, 1e-12}) {
      if (!(thr > 0.0)) continue;
      const bool cold = tmm::gjk_distance_below(core, h, thr);
      for (const Eigen::Vector3d& seed :
           {Eigen::Vector3d(exact.separation), left, Eigen::Vector3d(telemill::testing::draw3(u, rng))}) {
        Eigen::Vector3d dir = seed;
        ASSERT_EQ(tmm::gjk_distance_below(core, h, thr, &dir), cold)
            << "case " << i << " distance " << dist << " threshold " << thr << " seed " << seed.transpose();
        ++cases;
        if (seed.squaredNorm() > 0.0 && dir == Eigen::Vector3d(seed.normalized())) ++settled_by_seed;
      }
    }
  }
  EXPECT_GT(cases, 300000);
  EXPECT_GT(settled_by_seed, 50000);
}

// The distance from a cylinder core to a triangle, by nested ternary
// searches over the triangle's barycentric coordinates: the distance from
// a point to the core is convex, so each search converges, and nothing of
// GJK is shared.
double ternary_distance(const tmm::ToolCore& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        const Eigen::Vector3d& cc) {
  auto f = [&](double s, double t) { return point_core(c, a + s * (b - a) + t * (cc - a)); };
  auto minimise = [](double hi, auto&& g) {
    double lo = 0.0;
    for (int i = 0; i < 64; ++i) {
      const double m1 = lo + (hi - lo) / 3.0, m2 = hi - (hi - lo) / 3.0;
      if (g(m1) < g(m2)) {
        hi = m2;
      } else {
        lo = m1;
      }
    }
    return g(0.5 * (lo + hi));
  };
  return minimise(1.0, [&](double s) { return minimise(1.0 - s, [&](double t) { return f(s, t); }); });
}

// GJK on a cylinder core gets within 5e-8 mm of the distance on these runs:
// where the simplex of crowded rim points makes no progress in rounding, it
// goes on from the segment to the new support point. Without that, 4% of
// these runs stopped early, the worst 1.7e-7 mm short. (Rarer stalls remain
// on other inputs; see docs/mesh.md.)
TEST(Convex, CylinderDistanceConvergesPastCrowdedRimPoints) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int cases = 0, over_1nm = 0;
  double worst = 0.0;
  for (int i = 0; i < 1500; ++i) {
    const tmm::ToolCore core = random_core(rng, u, r01, true);
    const tmm::PointHull h = random_triangle(rng, u);
    const double dist = tmm::gjk_distance(core, h).distance;
    if (dist < 1e-6) continue;
    const double ref = ternary_distance(core, h.p[0], h.p[1], h.p[2]);
    ++cases;
    over_1nm += std::abs(dist - ref) > 1e-9;
    worst = std::max(worst, std::abs(dist - ref));
    ASSERT_NEAR(dist, ref, 5e-8) << "case " << i << " radius " << core.a;
  }
  std::printf("cylinder GJK: %d separated cases, %d off by more than 1e-9 mm, worst %.3g mm\n", cases, over_1nm, worst);
  EXPECT_GT(cases, 1000);
}

// A run warm-started from the last run's simplex gives the cold run's
// distance, as the core moves past one triangle in small steps (what the
// first-contact search does), in large jumps, and through the triangle.
TEST(Convex, WarmStartedDistanceAgreesWithTheColdOne) {
  std::mt19937 rng(37);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int runs = 0, touching = 0;
  double worst = 0.0;
  for (int trial = 0; trial < 4000; ++trial) {
    tmm::ToolCore core = random_core(rng, u, r01, trial % 2 != 0);
    const tmm::PointHull h = random_triangle(rng, u);
    // Small steps for three trials in four, jumps of up to 3 mm otherwise;
    // the core heads for the triangle's centroid, so many series end in
    // contact.
    const double step = trial % 4 == 3 ? 1.0 : 0.02;
    const Eigen::Vector3d aim = (h.p[0] + h.p[1] + h.p[2]) / 3.0 - core.reference();
    tmm::GjkSimplex warm;
    for (int k = 0; k < 40; ++k) {
      const tmm::GjkResult w = tmm::gjk_distance_near(core, h, warm, 0.0, 0.0);  // no slack: converged
      const tmm::GjkResult c = tmm::gjk_distance(core, h);
      ++runs;
      touching += c.distance == 0.0;
      // On a cylinder's rim GJK can stop short of its tolerance (a new
      // support point that makes no progress, in rounding) by up to a few
      // 1e-7 mm, cold or warm alike, so the two are held to 1e-6 mm of each
      // other. The warm run's closest points must be points of the core and
      // of the triangle, at its distance: a simplex that kept core points
      // from before the move would not be.
      worst = std::max(worst, std::abs(w.distance - c.distance));
      ASSERT_NEAR(w.distance, c.distance, 1e-6) << "trial " << trial << " step " << k;
      if (w.distance > 0.0) {
        ASSERT_LT(point_core(core, w.on_core), 1e-9) << "trial " << trial << " step " << k;
        ASSERT_LT((closest_on_triangle(w.on_hull, h.p[0], h.p[1], h.p[2]) - w.on_hull).norm(), 1e-9);
        ASSERT_NEAR((w.on_core - w.on_hull).norm(), w.distance, 1e-9);
      }
      const Eigen::Vector3d jitter = telemill::testing::draw3(u, rng) * (step / 6.0);
      const Eigen::Vector3d move = aim * (step / std::max(aim.norm(), 1e-9)) + jitter;
      core.axis_xy += move.head<2>();
      core.z0 += move.z();
      core.z1 += move.z();
    }
  }
  std::printf("warm start: %d runs, %d touching; worst difference to the cold run %.3g mm\n", runs, touching, worst);
  EXPECT_GT(touching, 5000);
  EXPECT_LT(touching, runs / 2);
}

// The tool's extent along a direction bounds every point of the swept tool
// (core, grown by the margin, at every point of the move) and is reached at
// both ends, for segment and cylinder cores. An extent too narrow would let a
// plane cull a triangle the tool really meets.
TEST(Convex, ToolExtentAlongBoundsTheSweptToolAndIsReached) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 20000; ++trial) {
    tmm::ToolCore core = random_core(rng, u, r01, trial % 2 != 0);
    core.margin = trial % 3 == 0 ? 0.0 : 1.5 * r01(rng);
    // Vertical, horizontal and general directions.
    Eigen::Vector3d n = telemill::testing::draw3(g, rng);
    if (trial % 7 == 0) n = Eigen::Vector3d(0.0, 0.0, trial % 2 == 0 ? 1.0 : -1.0);
    if (trial % 7 == 1) n.z() = 0.0;
    n.normalize();
    const Eigen::Vector3d d = telemill::testing::draw3(u, rng) * (trial % 4 == 0 ? 0.0 : 0.3);
    const tmm::Extent e = tmm::tool_extent_along(core, n, d);
    for (int k = 0; k < 50; ++k) {
      const double ang = 6.283185307179586 * r01(rng), rad = core.a * std::sqrt(r01(rng));
      Eigen::Vector3d p(core.axis_xy.x() + rad * std::cos(ang), core.axis_xy.y() + rad * std::sin(ang),
                        core.z0 + (core.z1 - core.z0) * r01(rng));
      const double grow = core.margin * std::cbrt(r01(rng));
      p += grow * telemill::testing::draw3(g, rng).normalized();
      p += r01(rng) * d;
      const double proj = n.dot(p);
      ASSERT_GE(proj, e.lo - 1e-12) << "trial " << trial;
      ASSERT_LE(proj, e.hi + 1e-12) << "trial " << trial;
    }
    // The ends are reached: the core's support point, moved to the margin,
    // at the end of the move that lies farther out.
    const double lo_reached = n.dot(core.support(-n)) - core.margin + std::min(0.0, n.dot(d));
    const double hi_reached = n.dot(core.support(n)) + core.margin + std::max(0.0, n.dot(d));
    ASSERT_NEAR(e.lo, lo_reached, 1e-12) << "trial " << trial;
    ASSERT_NEAR(e.hi, hi_reached, 1e-12) << "trial " << trial;
  }
}

namespace {

// A unit vector: straight up or down, level, or oblique, in turn, so the
// cylinder's bottom, side and rim each get their share.
template <typename Rng>
Eigen::Vector3d draw_normal(Rng& rng, int kind) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Vector3d n = telemill::testing::draw3(g, rng);
  if (kind == 0) n = Eigen::Vector3d(0.0, 0.0, n.z() < 0.0 ? -1.0 : 1.0);
  if (kind == 1) n.z() = 0.0;
  return n.normalized();
}

}  // namespace

// Against hulls whose distance from the cylinder is known exactly: a big
// triangle in a plane that keeps gap g from the cylinder, holding the foot
// of the cylinder's nearest point, and its sweep by a move that does not
// bring it nearer. A "no" for a threshold above g, or a "yes" for one below,
// is wrong; "undecided" (left to GJK) is allowed only around the rims.
TEST(Convex, CylinderWithinMatchesKnownGaps) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int yes = 0, no = 0, undecided = 0, undecided_off_rim = 0;
  for (int i = 0; i < 300000; ++i) {
    tmm::ToolCore core = random_core(rng, u, r01, true);
    core.a = 0.05 + core.a;
    const int kind = i % 3;
    const Eigen::Vector3d n = draw_normal(rng, kind);  // from the hull toward the core
    const double g = std::pow(10.0, -10.0 + 10.0 * r01(rng));
    const Eigen::Vector3d foot = core.support(-n) - g * n;
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    const double radius = 0.05 + 3.0 * r01(rng), turn = 6.3 * r01(rng);
    tmm::PointHull h;
    h.n = 3;
    for (int k = 0; k < 3; ++k) {
      const double ang = turn + 2.0 * M_PI * k / 3.0;
      h.p[static_cast<std::size_t>(k)] = foot + radius * (std::cos(ang) * e1 + std::sin(ang) * e2);
    }
    if (i % 2 == 1) {
      Eigen::Vector3d move = telemill::testing::draw3(u, rng);
      if (i % 4 == 1) move -= move.dot(n) * n;  // along the plane
      if (move.dot(n) < 0.0) move = -move;      // the copy, at p - move, lies beyond the plane
      for (int k = 3; k < 6; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
      h.n = 6;
      h.prism = true;
    }
    for (const double t : {g * (1.0 + 1e-6) + 1e-12, g * (1.0 - 1e-6) - 1e-12}) {
      if (!(t > 0.0)) continue;
      const tmm::Verdict v = tmm::cylinder_within(core, h, t);
      ASSERT_FALSE(v == tmm::Verdict::no && t > g) << "case " << i << " gap " << g << " threshold " << t;
      ASSERT_FALSE(v == tmm::Verdict::yes && t < g) << "case " << i << " gap " << g << " threshold " << t;
      yes += v == tmm::Verdict::yes;
      no += v == tmm::Verdict::no;
      undecided += v == tmm::Verdict::undecided;
      undecided_off_rim += v == tmm::Verdict::undecided && kind != 2;
    }
  }
  std::printf("cylinder_within on known gaps: %d yes, %d no, %d undecided (%d off the rims)\n", yes, no, undecided,
              undecided_off_rim);
  EXPECT_GT(yes, 150000);
  EXPECT_GT(no, 150000);
  EXPECT_EQ(undecided_off_rim, 0);
}

// Against GJK on random cores, triangles and sweeps, at thresholds near
// their distance and far from it. GJK's distance is a distance between two
// points of the sets, never below the true one: a "no" where it is below
// the threshold is wrong. A "yes" is checked against it as far as its own
// accuracy allows (some 1e-7 mm at worst on a rim, CylinderDistance-
// ConvergesPastCrowdedRimPoints). The sweep's nine pairs give what all
// fifteen give, moves along an edge included.
TEST(Convex, CylinderWithinAgreesWithGjk) {
  std::mt19937 rng(47);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int yes = 0, no = 0, undecided = 0, yes_beyond_1e9 = 0, pairs_compared = 0, small_clear = 0,
      small_clear_undecided = 0;
  for (int i = 0; i < 200000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    tmm::PointHull h = random_triangle(rng, u);
    if (i % 16 == 5 || i % 16 == 6) h.p[2] = Eigen::Vector3d(h.p[0].x(), h.p[0].y(), h.p[2].z());  // upright
    if (i % 16 == 7 || i % 16 == 8) h.p[1].z() = h.p[2].z() = h.p[0].z() = core.z0;  // level with the bottom
    if (i % 2 == 1) {
      Eigen::Vector3d move = telemill::testing::draw3(u, rng);
      if (i % 8 == 1) move = (0.3 + 2.0 * r01(rng)) * (h.p[1] - h.p[0]);  // along an edge
      if (i % 8 == 3) move.z() = 0.0;
      for (int k = 3; k < 6; ++k) h.p[static_cast<std::size_t>(k)] = h.p[static_cast<std::size_t>(k - 3)] - move;
      h.n = 6;
      h.prism = true;
    }
    const double dist = tmm::gjk_distance(core, h, 1e-12).distance;
    for (const double t :
         {dist * (1.0 - 1e-3), dist - 1e-6, dist + 1e-6, dist * (1.0 + 1e-3) + 1e-9, 1e-12, 1e-9, 3e-5, 0.5, 2.0}) {
      if (!(t > 0.0)) continue;
      const tmm::Verdict v = tmm::cylinder_within(core, h, t);
      ASSERT_FALSE(v == tmm::Verdict::no && dist < t - 1e-12)
          << "case " << i << " distance " << dist << " threshold " << t;
      if (v == tmm::Verdict::yes) {
        ASSERT_LT(dist, t + 1e-6) << "case " << i << " threshold " << t;
        yes_beyond_1e9 += dist >= t + 1e-9;
      }
      yes += v == tmm::Verdict::yes;
      no += v == tmm::Verdict::no;
      undecided += v == tmm::Verdict::undecided;
      // The stencil's thresholds are all below 1e-4 mm: there the rims'
      // corners are that small, and only a hull within them is undecided.
      if (t < 1e-4 && std::abs(dist - t) > 1e-4) {
        ++small_clear;
        small_clear_undecided += v == tmm::Verdict::undecided;
      }
      if (h.prism && std::abs(t - dist) > 1e-9 && v != tmm::Verdict::undecided) {
        tmm::PointHull all = h;
        all.prism = false;
        const tmm::Verdict w = tmm::cylinder_within(core, all, t);
        if (w != tmm::Verdict::undecided) {
          ASSERT_EQ(v, w) << "case " << i << " distance " << dist << " threshold " << t;
          ++pairs_compared;
        }
      }
    }
  }
  std::printf(
      "cylinder_within against GJK: %d yes (%d more than 1e-9 mm past the threshold by GJK), %d no, %d undecided "
      "(%d of %d at a threshold below 1e-4 mm, 1e-4 mm or more from the distance)\n",
      yes, yes_beyond_1e9, no, undecided, small_clear_undecided, small_clear);
  EXPECT_GT(yes, 400000);
  EXPECT_GT(no, 600000);
  EXPECT_GT(small_clear, 400000);
  EXPECT_EQ(small_clear_undecided, 0);
  EXPECT_LT(yes_beyond_1e9, yes / 1000);
  EXPECT_GT(pairs_compared, 250000);
  // What it leaves to GJK: a core with a margin, a non-positive threshold.
  tmm::ToolCore ball_core{{0.0, 0.0}, 0.0, 1.0, 0.0, 0.5};
  tmm::PointHull h = random_triangle(rng, u);
  EXPECT_EQ(tmm::cylinder_within(ball_core, h, 1e-12), tmm::Verdict::undecided);
  ball_core.a = 0.5;
  EXPECT_EQ(tmm::cylinder_within(ball_core, h, 1e-12), tmm::Verdict::undecided);
  ball_core.margin = 0.0;
  EXPECT_EQ(tmm::cylinder_within(ball_core, h, 0.0), tmm::Verdict::undecided);
}

// cylinder_triangle_distance() against GJK converged to 1e-12 mm, over
// random cylinders and triangles (upright and level ones among them, and
// triangles whose edges pass close by a rim): wherever it answers, the same
// distance, and the direction GJK separates along. It declines only near
// contact.
TEST(Convex, CylinderTriangleDistanceAgreesWithGjk) {
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  int answered = 0, on_face = 0, declined_clear = 0, clear = 0, gjk_above = 0, gjk_far_above = 0;
  for (int i = 0; i < 300000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    tmm::PointHull h = random_triangle(rng, u);
    if (i % 16 == 5) h.p[2] = Eigen::Vector3d(h.p[0].x(), h.p[0].y(), h.p[2].z());     // upright
    if (i % 16 == 7) h.p[1].z() = h.p[2].z() = h.p[0].z() = core.z0 - 0.1 * r01(rng);  // level, below
    if (i % 16 == 9) {
      // An edge through a point just off the bottom rim.
      const double ang = 6.283185307179586 * r01(rng);
      const Eigen::Vector3d rim(core.axis_xy.x() + core.a * std::cos(ang), core.axis_xy.y() + core.a * std::sin(ang),
                                core.z0);
      const Eigen::Vector3d off = rim + 1e-3 * r01(rng) * telemill::testing::draw3(u, rng).normalized();
      const Eigen::Vector3d dir = telemill::testing::draw3(u, rng).normalized();
      h.p[0] = off - r01(rng) * dir;
      h.p[1] = off + r01(rng) * dir;
    }
    const Eigen::Vector3d cross = (h.p[1] - h.p[0]).cross(h.p[2] - h.p[0]);
    if (!(cross.norm() > 1e-9)) continue;
    const tmm::GjkResult g = tmm::gjk_distance(core, h, 1e-12);
    double f = -1.0;
    Eigen::Vector3d n;
    const Eigen::Vector3d nu = cross.normalized();
    const bool ok = tmm::cylinder_triangle_distance(core, h.p[0], h.p[1], h.p[2], nu, f, n);
    if (g.distance > 1e-4) {
      ++clear;
      declined_clear += !ok;
    }
    if (!ok) continue;
    ++answered;
    on_face += std::abs(std::abs(n.dot(nu)) - 1.0) < 1e-15;
    // GJK's distance is a distance between points of the two: never below
    // the true one, and short of converging on a rim by up to some 1e-8.
    ASSERT_LE(f, g.distance + 1e-12 + 1e-12 * g.distance) << "case " << i;
    // Nor above the lower bound its separating plane gives, where it ends
    // with one (some 1e-7 mm below, where it stalled on a rim).
    if (g.lower > 0.0) {
      ASSERT_GE(f, g.lower - 1e-12) << "case " << i;
    }
    gjk_far_above += f < g.distance - 1e-7;
    gjk_above += f < g.distance - 1e-9;
    ASSERT_NEAR(n.norm(), 1.0, 1e-12) << "case " << i;
    if (g.distance > 1e-3) {
      ASSERT_GT(n.dot(g.separation.normalized()), 1.0 - 1e-6) << "case " << i;
    }
  }
  std::printf(
      "cylinder_triangle_distance answered %d (%d on the face; GJK more than 1e-9 mm above it in %d, 1e-7 mm in %d); "
      "declined %d of %d 1e-4 mm or more away\n",
      answered, on_face, gjk_above, gjk_far_above, declined_clear, clear);
  // GJK stops short on a rim now and then (0.4% of these, by up to 1e-7 mm).
  EXPECT_LT(gjk_above, answered / 100);
  EXPECT_LT(gjk_far_above, answered / 10000);
  EXPECT_GT(answered, 100000);
  EXPECT_GT(on_face, 5000);
  EXPECT_EQ(declined_clear, 0);
}

// Known gaps: a big facet around the foot of the cylinder's support, at a
// gap g off its plane (the plane's distance); a level edge off the bottom
// rim, in the plane whose normal points at the rim (the foot on the edge);
// and a facet beside the side whose plane holds the axis, so that the plane
// cuts the cylinder (its corner nearest).
TEST(Convex, CylinderTriangleDistanceMatchesKnownGaps) {
  std::mt19937 rng(59);
  std::uniform_real_distribution<double> u(-3.0, 3.0), r01(0.0, 1.0);
  for (int i = 0; i < 100000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    Eigen::Vector3d n = telemill::testing::draw3(u, rng).normalized();
    if (i % 8 == 0) n = Eigen::Vector3d::UnitZ();
    if (i % 8 == 1) n = Eigen::Vector3d(n.x(), n.y(), 0.0).normalized();
    const double hxy = std::hypot(n.x(), n.y());
    Eigen::Vector3d s(core.axis_xy.x(), core.axis_xy.y(),
                      n.z() > 0.0 ? core.z0 : (n.z() < 0.0 ? core.z1 : 0.5 * (core.z0 + core.z1)));
    if (hxy > 0.0) s.head<2>() -= core.a * n.head<2>() / hxy;
    const double g = std::pow(10.0, -6.0 + 6.0 * r01(rng));
    const Eigen::Vector3d foot = s - g * n;
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    std::array<Eigen::Vector3d, 3> p{foot + 9.0 * e1, foot - 4.5 * e1 + 8.0 * e2, foot - 4.5 * e1 - 8.0 * e2};
    if (i % 2 == 1) std::swap(p[1], p[2]);
    double f = -1.0;
    Eigen::Vector3d got;
    const Eigen::Vector3d given = i % 4 < 2 ? n : Eigen::Vector3d(-n);
    ASSERT_TRUE(tmm::cylinder_triangle_distance(core, p[0], p[1], p[2], given, f, got)) << "case " << i;
    ASSERT_NEAR(f, g, 1e-12 + 1e-9 * g) << "case " << i;
    ASSERT_GT(got.dot(n), 1.0 - 1e-12) << "case " << i;
  }
  // A level edge just off the bottom rim, square to the radius there, in
  // the plane whose normal points from it to the rim: the rim's nearest
  // point to that plane is its foot on the edge, so the gap is exact.
  for (int i = 0; i < 20000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    const double ang = 6.283185307179586 * r01(rng), g = std::pow(10.0, -6.0 + 6.0 * r01(rng));
    const Eigen::Vector3d radial(std::cos(ang), std::sin(ang), 0.0), along(-std::sin(ang), std::cos(ang), 0.0);
    const Eigen::Vector3d rim(core.axis_xy.x() + core.a * radial.x(), core.axis_xy.y() + core.a * radial.y(), core.z0);
    // Outside the radius by 0.3 g, below the bottom by 0.4 g: 0.5 g away.
    const Eigen::Vector3d at = rim + 0.3 * g * radial - 0.4 * g * Eigen::Vector3d::UnitZ();
    // In that plane, the triangle reaching outward and up from the edge.
    const Eigen::Vector3d out = 0.8 * radial + 0.6 * Eigen::Vector3d::UnitZ();
    const std::array<Eigen::Vector3d, 3> p{at - along, at + along, at + out};
    const Eigen::Vector3d nu = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
    double f = -1.0;
    Eigen::Vector3d got;
    if (!tmm::cylinder_triangle_distance(core, p[0], p[1], p[2], nu, f, got)) {
      ASSERT_LT(0.5 * g, 2e-7) << "case " << i;  // declined only near its floor
      continue;
    }
    ASSERT_NEAR(f, 0.5 * g, 1e-12 + 1e-9 * g) << "case " << i;
    ASSERT_GT(got.dot(-0.6 * radial + 0.8 * Eigen::Vector3d::UnitZ()), 1.0 - 1e-6) << "case " << i;
  }
  // A triangle beside the side whose plane holds the axis (so the plane
  // cuts the cylinder): it reaches out radially from a corner g off the
  // side, which is the nearest point.
  for (int i = 0; i < 20000; ++i) {
    tmm::ToolCore core = random_cylinder(rng, u, r01);
    core.z1 = core.z0 + 0.1 + 3.0 * r01(rng);
    const double ang = 6.283185307179586 * r01(rng), g = std::pow(10.0, -6.0 + 6.0 * r01(rng));
    const Eigen::Vector3d radial(std::cos(ang), std::sin(ang), 0.0);
    const Eigen::Vector3d mid(core.axis_xy.x(), core.axis_xy.y(), 0.5 * (core.z0 + core.z1));
    const double half = 0.5 * (core.z1 - core.z0);
    const Eigen::Vector3d z = 0.9 * half * Eigen::Vector3d::UnitZ();
    const std::array<Eigen::Vector3d, 3> p{mid + (core.a + g) * radial, mid + (core.a + g + 1.0) * radial + z,
                                           mid + (core.a + g + 1.0) * radial - z};
    const Eigen::Vector3d nu = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
    double f = -1.0;
    Eigen::Vector3d got;
    if (!tmm::cylinder_triangle_distance(core, p[0], p[1], p[2], nu, f, got)) {
      ASSERT_LT(g, 2e-7) << "case " << i;
      continue;
    }
    ASSERT_NEAR(f, g, 1e-12 + 1e-9 * g) << "case " << i;
    ASSERT_GT(got.dot(-radial), 1.0 - 1e-6) << "case " << i;
  }
}
