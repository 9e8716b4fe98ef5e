#include "telemill/mesh/mesh_stencil.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace telemill::mesh {
namespace {

// Touching is allowed: collides() asks whether the tool shrunk by this much
// overlaps anything, so an exact touch (distance 0, as the analytic scenes
// leave the tool) is free while any real penetration is not.
constexpr double kTouchMm = 1e-7;
// Distances at or below this count as contact in the tests below.
constexpr double kContactEpsMm = 1e-12;
// The bracket of the lift off a convex surface is refined to this fraction
// of the lift.
constexpr double kLiftRefine = 0.25;
// The triangles gathered for a lift's bracket come this much nearer than
// the lift itself, far above GJK's error (some 1e-7 mm on a flat hull).
constexpr double kNearSlackMm = 1e-5;
// How loose a conservative-advancement step's distance may be, as a
// fraction of how far it is above the stop.
constexpr double kAdvanceSlack = 0.5;
// The advancement ends once the tool is within this fraction of its stop
// distance above it. Each step lands on the tangent's root, short of the
// stop where the distance curves (on a cylinder's rim), so the stop itself
// is only approached: a flat end mill's advancement took 8.4 GJK runs per
// triangle on the 1M relief, 1 in 50 of them all 24; with this, 3.3.
constexpr double kStopSlack = 0.25;
// The advancement's GJK runs are exact to this near the stop.
constexpr double kAdvanceTolMm = 1e-9;

// The core (without its margin) moving by d, as the box tests see it: the
// box its axis sweeps, its disc's radius and its heights, swept. Made once
// per query (and per narrowing), so that each box test is a comparison of
// two boxes: growing every box by the move, as before, cost a ball end
// mill's step 6% more instructions.
struct SweptAxis {
  SweptAxis(const ToolCore& c, const Eigen::Vector3d& d)
      : x0(c.axis_xy.x() + std::min(d.x(), 0.0)),
        x1(c.axis_xy.x() + std::max(d.x(), 0.0)),
        y0(c.axis_xy.y() + std::min(d.y(), 0.0)),
        y1(c.axis_xy.y() + std::max(d.y(), 0.0)),
        z0(c.z0 + std::min(d.z(), 0.0)),
        z1(c.z1 + std::max(d.z(), 0.0)),
        a(c.a) {}
  explicit SweptAxis(const ToolCore& c) : SweptAxis(c, Eigen::Vector3d::Zero()) {}
  double x0, x1, y0, y1, z0, z1, a;
};

// Squared distance between the swept core (without its margin) and a box.
// Both are a 2-D set times a z-interval, so the distance splits into a
// horizontal and a vertical part. It stays squared, without the square
// roots, because every node of every traversal makes this test.
[[gnu::always_inline]] inline double box_gap2(const SweptAxis& c, const Eigen::Vector3d& lo,
                                              const Eigen::Vector3d& hi) {
  const double dx = std::max({lo.x() - c.x1, 0.0, c.x0 - hi.x()});
  const double dy = std::max({lo.y() - c.y1, 0.0, c.y0 - hi.y()});
  const double gz = std::max({lo.z() - c.z1, 0.0, c.z0 - hi.z()});
  double gxy2 = dx * dx + dy * dy;
  if (c.a > 0.0) {
    // A box within the disc's reach horizontally (most boxes a query meets
    // lie under or beside the tool) has no horizontal gap, and needs no
    // square root: the correctly rounded root of a.a is a itself, so this
    // is the value the root below would give, bit for bit.
    if (gxy2 <= c.a * c.a) {
      gxy2 = 0.0;
    } else {
      const double gxy = std::sqrt(gxy2) - c.a;
      gxy2 = gxy * gxy;
    }
  }
  return gxy2 + gz * gz;
}

// Whether the tool (core grown by its margin) is at least `threshold` from a box.
bool box_far(const ToolCore& c, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double threshold) {
  const double reach = threshold + c.margin;
  if (reach <= 0.0) return true;
  return box_gap2(SweptAxis(c), lo, hi) >= reach * reach;
}

// The same bound for a box (its centre and half-diagonal).
double swept_box_lower_bound(const ToolCore& c, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                             const Eigen::Vector3d& d, double enough) {
  return swept_ball_lower_bound(c, 0.5 * (lo + hi), d, 0.5 * (hi - lo).norm(), enough);
}

// A tool (core c) moving by d, for the swept box tests.
struct MovingCore {
  MovingCore(const ToolCore& core, const Eigen::Vector3d& move)
      : c(core), d(move), d_norm(move.norm()), axis(core, move) {}
  ToolCore c;
  Eigen::Vector3d d;
  double d_norm;
  SweptAxis axis;
};

// Swept-box rejection: the box against the box the core sweeps, and, when
// the move is long against the box, the stick bound as well. `gap2`, when
// given, gets the squared gap (box_gap2), an ordering key for the walk.
[[gnu::always_inline]] inline bool swept_box_far(const MovingCore& m, const Eigen::Vector3d& lo,
                                                 const Eigen::Vector3d& hi, double threshold, double* gap2 = nullptr) {
  const ToolCore& c = m.c;
  const Eigen::Vector3d& d = m.d;
  const double d_norm = m.d_norm;
  const double reach = threshold + c.margin;
  if (reach <= 0.0) return true;
  const double g2 = box_gap2(m.axis, lo, hi);
  if (gap2) *gap2 = g2;
  if (g2 >= reach * reach) return true;
  // Worth its cost only when the move is long against the box (compared
  // squared: this runs for every node and triangle a swept query meets).
  return d_norm * d_norm > 4.0 * (hi - lo).squaredNorm() && swept_box_lower_bound(c, lo, hi, d, threshold) >= threshold;
}

// Cull tests by planes, beside the boxes. Along any unit direction n the
// tool swept over a move spans tool_extent_along(); whatever lies wholly
// beyond that span by the threshold is at least the threshold away. Boxes,
// aligned to the coordinate axes, bound a sloping patch of fine facets badly
// (their corners stand off the patch by up to the box's height), so under a
// tool on a curved part most triangles near it pass their box test. Two
// kinds of plane see what the boxes cannot:
// - the node's slab (TriangleBvh), along the mean normal of its triangles,
//   and a triangle's own plane: a concave patch lies below the tool's
//   tangent plane at the patch, and the tool above it;
// - the search's contact normals (CullAxes): on a convex surface the
//   tangent plane at the contact has the whole neighbourhood below it.
// The guard keeps them from ever culling what GJK, good to 1e-7 mm on flat
// hulls, would still call a hit, so the answers stay GJK's.
constexpr double kPlaneGuardMm = 1e-6;

class PlaneCulls {
 public:
  // For the tool (core c) moving by d, and hits closer than threshold_mm.
  PlaneCulls(bool enabled, const CullAxes& axes, const ToolCore& c, const Eigen::Vector3d& d, double threshold_mm)
      : enabled_(enabled), core_(c), d_(d), gap_(threshold_mm + kPlaneGuardMm), count_(enabled ? axes.count : 0) {
    // Only the axes in use: the rest of the array is never set.
    for (int i = 0; i < count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      n_[k] = axes.n[k];
      limit_[k] = tool_extent_along(core_, n_[k], d_).lo - gap_;
    }
  }
  bool node_far(const BvhNode& nd) const {
    if (!enabled_) return false;
    if (slab_far(nd.n, nd.dmin, nd.dmax)) return true;
    const Eigen::Vector3d c = 0.5 * (nd.lo + nd.hi), h = 0.5 * (nd.hi - nd.lo);
    for (int i = 0; i < count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (n_[k].dot(c) + n_[k].cwiseAbs().dot(h) <= limit_[k]) return true;
    }
    return false;
  }
  // A triangle, by the contact normals and by its own plane.
  bool triangle_far(const Triangle& t, const TrianglePlane& own) const {
    return enabled_ && (axes_far(t) || slab_far(own.n, own.dmin, own.dmax));
  }

 private:
  bool axes_far(const Triangle& t) const {
    for (int i = 0; i < count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (std::max({n_[k].dot(t.a), n_[k].dot(t.b), n_[k].dot(t.c)}) <= limit_[k]) return true;
    }
    return false;
  }
  // The tool stays clear of the slab dmin <= n . p <= dmax, on either side.
  bool slab_far(const Eigen::Vector3d& n, double dmin, double dmax) const {
    const Extent e = tool_extent_along(core_, n, d_);
    return e.lo - dmax >= gap_ || dmin - e.hi >= gap_;
  }

  bool enabled_;
  ToolCore core_;
  Eigen::Vector3d d_;
  double gap_;
  std::array<Eigen::Vector3d, 4> n_;
  std::array<double, 4> limit_{};
  int count_;
};

// A walk's cull for a tool standing still, about what comes within
// threshold_mm of it: a node goes when its box or its slab keeps that far,
// and its key is the box's squared gap. No contact normals to cull along:
// the node slabs, and for the leaves the triangles' own planes (`planes`).
struct StaticCull {
  StaticCull(bool plane_culls, const ToolCore& c, double threshold_mm)
      : axis(c),
        reach2((threshold_mm + c.margin) * (threshold_mm + c.margin)),
        planes(plane_culls, CullAxes{}, c, Eigen::Vector3d::Zero(), threshold_mm) {}
  bool operator()(const BvhNode& nd, double& key) const {
    key = box_gap2(axis, nd.lo, nd.hi);
    return key >= reach2 || planes.node_far(nd);
  }
  SweptAxis axis;
  double reach2;
  PlaneCulls planes;
};

// The contact normals a search keeps, as the axes its queries cull along.
CullAxes axes_of(const std::array<Eigen::Vector3d, 3>& normals, int count) {
  CullAxes axes;
  for (int i = 0; i < count; ++i) axes.n[static_cast<std::size_t>(axes.count++)] = normals[static_cast<std::size_t>(i)];
  return axes;
}

// The triangle's own box: an exact, cheap rejection before GJK.
Eigen::Vector3d lo_of(const Triangle& t) {
  return t.a.cwiseMin(t.b).cwiseMin(t.c);
}
Eigen::Vector3d hi_of(const Triangle& t) {
  return t.a.cwiseMax(t.b).cwiseMax(t.c);
}

PointHull hull_of(const Triangle& t) {
  PointHull h;
  h.p[0] = t.a;
  h.p[1] = t.b;
  h.p[2] = t.c;
  h.n = 3;
  return h;
}

// The triangle seen from a tool moving by d: its hull with its copy shifted by -d.
PointHull swept_hull_of(const Triangle& t, const Eigen::Vector3d& d) {
  PointHull h;
  h.p[0] = t.a;
  h.p[1] = t.b;
  h.p[2] = t.c;
  h.p[3] = t.a - d;
  h.p[4] = t.b - d;
  h.p[5] = t.c - d;
  h.n = 6;
  h.prism = true;
  return h;
}

double tool_distance(const ToolCore& c, const PointHull& h) {
  return gjk_distance(c, h).distance - c.margin;
}

// tool_distance(c, h) < threshold, settled as early as GJK's bounds allow.
bool tool_closer_than(const ToolCore& c, const PointHull& h, double threshold_mm) {
  return gjk_distance_below(c, h, threshold_mm + c.margin);
}

// Whether the tool (core c and its margin) comes within threshold_mm of the
// hull, decided in the plane (cylinder_within) where that can: the tool
// comes within t of it where its core, margin aside, comes within t plus
// the margin. For a bull-nose tool that decides the tests against its side
// and its flat end, off the rims' half a millimetre, exactly, where GJK is
// good to 1e-9 mm: a tool resting against a wall 5.6e-11 mm inside the
// touch tool was free by GJK on the start and met by GJK on every move from
// it, and stood still for 30 steps. Undecided for a core with no disc.
Verdict cylinder_verdict(const ToolCore& c, const PointHull& h, double threshold_mm) {
  ToolCore bare = c;
  bare.margin = 0.0;
  return cylinder_within(bare, h, threshold_mm + c.margin);
}

// The same as tool_closer_than(), decided in the plane where
// `exact_cylinders` asks for it and it can.
bool tool_closer_than(const ToolCore& c, const PointHull& h, double threshold_mm, bool exact_cylinders) {
  if (exact_cylinders) {
    const Verdict v = cylinder_verdict(c, h, threshold_mm);
    if (v != Verdict::undecided) return v == Verdict::yes;
  }
  return tool_closer_than(c, h, threshold_mm);
}

// A second opinion on a swept hit, from the start alone. GJK on the hull of
// a long move is ill-conditioned near contact: for a start that touches a
// facet within 1e-10 mm and moves away from it, it put the swept tool
// 1.2e-10 mm inside, and every move from there was refused. Touching within
// rounding is where the braking guard leaves the tool, so this decides
// whether it can leave. For a tool with a margin (a ball or a corner radius)
// the core stands that far off the triangle, so its distance there is well
// conditioned. That distance is convex along a translation, with slope
// d . n at the start (n the unit separation), so a move that leaves along n
// never comes nearer than the start. GJK's own bounds (the distance lies
// between its separating plane's gap and its result) put the separation s
// it returns within e = acos(gap / distance) of n, so a move with
// d . s > 2 e |d| leaves. Near contact e is some 1e-5 rad: a bull-nose tool
// resting on a wall 1.01e-12 mm beyond the threshold, drawn away at 2e-4
// rad, stood still under a fixed slope of 1e-2. A flat end mill touches
// with its core, where the separation is lost in rounding: no second
// opinion.
constexpr double kLeaveMarginMm = 1e-3;

bool leaves_along_separation(const ToolCore& c, const Triangle& t, const Eigen::Vector3d& d, double threshold_mm) {
  if (c.margin < kLeaveMarginMm) return false;
  const GjkResult g = gjk_distance(c, hull_of(t));
  if (!(g.distance - c.margin >= threshold_mm) || !(g.lower > 0.0)) return false;
  const double cos_bound = std::min(1.0, g.lower / g.distance);
  const double error_rad = std::sqrt(1.0 - cos_bound * cos_bound);
  return d.dot(g.separation) > (2.0 * error_rad + 1e-9) * d.norm() * g.separation.norm();
}

// The contact normal (C-space, away from the triangle) of a core at core
// distance g.distance from it: GJK's separation direction. A core that
// touches (a flat end mill has no margin, so it touches with its core) gives
// that direction only to 1e-9 mm over a vanishing gap, or none: at an edge
// the valid normals fill a cone, and the face normal, the old fallback, is
// the wrong one when the tool touches the edge with its side (it forbids
// sliding down the other face, and the tool stayed put). So a core closer
// than 1e-7 mm takes the direction from a copy shrunk by 1e-6 mm, where the
// gap is defined, or, overlapping deeper, by 1e-5 mm; only a deeper overlap
// still falls back to the face normal. The smaller shrink comes first
// because a shrunk copy can lose the feature the tool touches: a flat end
// mill whose rim lay on a wall's top face 1.7e-6 mm past its edge, shrunk
// by 1e-5 mm, lay wholly past the edge, whose slanted normal forbade both
// the slide over the top and (with the wall's side) the way down.
Eigen::Vector3d contact_normal(const ToolCore& c, const PointHull& h, const GjkResult& g, const Triangle& t) {
  constexpr double kTrustMm = 1e-7;
  if (g.distance >= kTrustMm && g.separation.norm() > 1e-12) return g.separation.normalized();
  for (const double shrink_mm : {1e-6, 1e-5}) {
    ToolCore shrunk = c;
    shrunk.a = std::max(0.0, c.a - shrink_mm);
    shrunk.z0 += shrink_mm;
    shrunk.z1 -= shrink_mm;
    const GjkResult gs = gjk_distance(shrunk, h);
    if (gs.distance > 1e-12 && gs.separation.norm() > 1e-12) return gs.separation.normalized();
  }
  Eigen::Vector3d fn = (t.b - t.a).cross(t.c - t.a).normalized();
  const Eigen::Vector3d centre(c.axis_xy.x(), c.axis_xy.y(), 0.5 * (c.z0 + c.z1));
  if (fn.dot(centre - t.a) < 0.0) fn = -fn;
  return fn;
}

// For a core with no margin (a flat end mill), whose tests are decided
// exactly in the plane (cylinder_within): a contact normal within 1e-6 rad
// of one that its contacts have exactly, taken as that one. Those are the
// face's own normal (the tool on the face), straight up or down (its bottom
// or top on an edge or a corner), and level (its side on one). Near such a
// contact it is the right one (elsewhere it bounds the cone of valid ones),
// and GJK's direction is off by up to some 1e-9 rad: a slide along a level
// face by 0.4 mm sank 3.5e-10 mm, into a judge that the start, resting a
// rounding away from it, cleared by 7e-12, and the exact judge (as
// sweep_collides() would) refused every move from there. The other tools'
// tests are GJK's, with its error.
Eigen::Vector3d snapped_normal(const Eigen::Vector3d& n, const ToolCore& c, const Triangle& t,
                               const TrianglePlane& plane) {
  constexpr double kSnapCos = 1.0 - 5e-13;  // cos(1e-6 rad)
  constexpr double kSnapSin = 1e-6;
  const Eigen::Vector3d centre(c.axis_xy.x(), c.axis_xy.y(), 0.5 * (c.z0 + c.z1));
  const Eigen::Vector3d fn = plane.n.dot(centre - t.a) < 0.0 ? Eigen::Vector3d(-plane.n) : plane.n;
  if (n.dot(fn) >= kSnapCos) return fn;
  if (std::abs(n.z()) >= kSnapCos) return Eigen::Vector3d(0.0, 0.0, n.z() > 0.0 ? 1.0 : -1.0);
  if (std::abs(n.z()) <= kSnapSin) return Eigen::Vector3d(n.x(), n.y(), 0.0).normalized();
  return n;
}

// Smallest-norm correction of target onto {y : n_i . (y - x) >= 0}: tries
// every active set (at most 3 planes, so 8 sets) and keeps the nearest
// feasible projection.
Eigen::Vector3d project_onto_cone(const Eigen::Vector3d& target, const Eigen::Vector3d& x,
                                  const std::array<Eigen::Vector3d, 3>& n, int count) {
  Eigen::Vector3d best = x;
  double best_d2 = (x - target).squaredNorm();
  const Eigen::Vector3d r = target - x;
  for (int mask = 0; mask < (1 << count); ++mask) {
    int k = 0;
    std::array<int, 3> idx{};
    for (int i = 0; i < count; ++i) {
      if (mask & (1 << i)) idx[static_cast<std::size_t>(k++)] = i;
    }
    Eigen::Vector3d y = target;
    if (k == 2) {
      // On both planes: the line of their intersection, from the cross
      // product, which stays well defined for nearly parallel planes (two
      // facets of a smooth surface, or two triangles sharing the edge the
      // tool touches), where the normal equations below are singular.
      const Eigen::Vector3d e = n[static_cast<std::size_t>(idx[0])].cross(n[static_cast<std::size_t>(idx[1])]);
      if (e.squaredNorm() < 1e-24) continue;  // parallel: the single planes cover it
      const Eigen::Vector3d u = e.normalized();
      y = x + u * u.dot(r);
    } else if (k > 0) {
      Eigen::Matrix3d nm = Eigen::Matrix3d::Zero();
      for (int j = 0; j < k; ++j) nm.col(j) = n[static_cast<std::size_t>(idx[static_cast<std::size_t>(j)])];
      // Unused columns are zero; a unit diagonal there keeps the system regular.
      Eigen::Matrix3d gm = nm.transpose() * nm;
      for (int j = k; j < 3; ++j) gm(j, j) = 1.0;
      const Eigen::Vector3d rhs = nm.transpose() * r;
      const double det = gm.determinant();
      if (std::abs(det) < 1e-9) continue;  // dependent planes: another set covers it
      const Eigen::Vector3d mu = gm.inverse() * rhs;
      y = target - nm * mu;
    }
    // Feasible within 1e-9 mm, the approach first_contact() takes for a
    // tangent move: two triangles sharing the edge the tool touches give the
    // same normal only up to rounding, and judged exactly each refused the
    // other's projection, leaving only the start.
    bool feasible = true;
    for (int i = 0; i < count; ++i) {
      if (n[static_cast<std::size_t>(i)].dot(y - x) < -1e-9) feasible = false;
    }
    if (!feasible) continue;
    const double d2 = (y - target).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = y;
    }
  }
  return best;
}

// The local set: the leaves near the tool, gathered by one walk and shared
// by the queries that follow. One analysis step asks a dozen questions
// (first contacts, swept checks, lifts) about moves a step long, and each
// walked the index from its root, cold: a third of a step's time at 1M
// triangles was cache misses. A set holds every leaf whose box comes within
// radius_mm of the real tool standing at the set's centre. A query whose
// moves keep within m of that centre, about triangles closer than t to a
// tool no bigger than the real one (every tool the queries use is a shrunk
// copy of it), can only meet triangles within m + t of the real tool at the
// centre: when m + t <= radius_mm, the set holds all it can meet. The set
// is per thread, so the const queries stay safe to call from several
// threads, and of fixed size, so gathering it never allocates: a larger
// neighbourhood walks the whole index, as before.
constexpr int kLocalCapacity = 2048;
struct LocalSet {
  std::uint64_t owner{0};  // the stencil's id_, 0 for none
  std::array<double, 3> centre{};
  double radius_mm{-1.0};
  int count{0};
  // A walk over the set is running: a query made from inside it (none is,
  // today) must not gather the set again under it.
  bool busy{false};
  std::array<std::uint32_t, kLocalCapacity> leaves{};
};
constinit thread_local LocalSet t_local{};
std::atomic<std::uint64_t> g_next_stencil_id{1};

// Each thread's last separation direction for the triangles it tested,
// direct-mapped by triangle index (the index orders triangles by place, so
// the triangles near the tool rarely share a slot). The same triangles come
// back in every query of a step and of the next steps (the search's passes,
// the swept checks, the lift), and a flat end mill's cold boolean run took
// some 7 GJK iterations on its rim even where it proved a gap of 1e-3 mm.
// A direction's plane is only tried first: a stale one, or one another
// stencil left, costs a support pair and changes no answer. A new stencil (or another one
// asked in between) opens a new generation instead of clearing the slots.
constexpr std::uint32_t kDirectionSlots = 4096;
struct DirectionCache {
  std::uint64_t owner{0};
  std::uint32_t generation{0};
  std::array<std::uint32_t, kDirectionSlots> triangle{};
  std::array<std::uint32_t, kDirectionSlots> written{};  // the generation that wrote the slot
  std::array<std::array<float, 3>, kDirectionSlots> direction{};
};
constinit thread_local DirectionCache t_directions{};

// Each thread's last triangles a swept query met, latest first. The swept
// queries of a step that meet something (the straight move into the part,
// the chord that dips, a lift too small, the braking path) mostly meet the
// same few facets, and a walk found them only after tens of leaves. A
// boolean query tries them first, but takes only what the tool, shrunk by
// kClearHitMm, still meets: a triangle the tool overlaps that deeply is one
// every cull of the walk lets through (each is an exact lower bound on the
// distance, and the plane culls' guard is that wide too) and every GJK test
// of the walk calls met, so the walk would answer the same. A triangle GJK
// calls met only within its own error (1e-7 mm on the flat hull of a move
// tangent to a face) may be one whose box the walk's exact bounds rule out.
constexpr int kRecentHits = 4;
constexpr double kClearHitMm = 1e-6;
struct RecentHits {
  std::uint64_t owner{0};
  int count{0};
  std::array<std::uint32_t, kRecentHits> triangle{};
};
constinit thread_local RecentHits t_hits{};

// Each thread's last search's contact normals, for the braking guard's
// sweeps that follow it: any direction is an exact cull, and these see the
// curve of the surface the tool slides on, where boxes and node slabs see
// little. A stale set, or another stencil's, culls less and changes nothing.
struct LastNormals {
  std::uint64_t owner{0};
  int count{0};
  std::array<std::array<double, 3>, 3> n{};
};
constinit thread_local LastNormals t_last_normals{};

// This thread's last search's contact normals, if it searched the stencil
// `owner`, as cull axes.
CullAxes last_normals(std::uint64_t owner) {
  CullAxes axes;
  if (t_last_normals.owner != owner) return axes;
  for (int i = 0; i < t_last_normals.count; ++i) {
    const auto& ni = t_last_normals.n[static_cast<std::size_t>(i)];
    axes.n[static_cast<std::size_t>(axes.count++)] = Eigen::Vector3d(ni[0], ni[1], ni[2]);
  }
  return axes;
}

// This thread's recent hits, for the stencil `owner`.
RecentHits& recent_hits(std::uint64_t owner) {
  RecentHits& recent = t_hits;
  if (recent.owner != owner) {
    recent.owner = owner;
    recent.count = 0;
  }
  return recent;
}

void remember_hit(RecentHits& recent, std::uint32_t triangle) {
  int at = recent.count;
  for (int i = 0; i < recent.count; ++i) {
    if (recent.triangle[static_cast<std::size_t>(i)] == triangle) at = i;
  }
  // The latest first; the oldest falls out.
  for (int i = std::min(at, kRecentHits - 1); i > 0; --i)
    recent.triangle[static_cast<std::size_t>(i)] = recent.triangle[static_cast<std::size_t>(i - 1)];
  recent.triangle[0] = triangle;
  recent.count = std::min(recent.count + (at == recent.count ? 1 : 0), kRecentHits);
}

// A set is gathered this far around the query that asks for it (at least
// twice what that query needs), so that the next queries of the step, and
// of the next steps, still fit. 1M-triangle relief, 1 kHz: 0.15 mm
// gathers 150-170 leaves on average.
constexpr double kLocalRadiusMm = 0.15;
// Queries that need more walk the whole index: a braking guard's sweep runs
// up to the stopping distance, half a millimetre or more at speed, and a set
// that large costs more to gather than the walks it saves.
constexpr double kLocalMaxNeedMm = 0.1;
// GJK's answers are trusted to this, so a set keeps this much more.
constexpr double kLocalSlackMm = 1e-6;

}  // namespace

ToolModel ToolModel::from(const ToolShape& t) {
  if (!(t.radius_mm > 0.0) || !std::isfinite(t.radius_mm)) {
    throw std::invalid_argument("tool: radius_mm must be positive and finite, got " + std::to_string(t.radius_mm));
  }
  if (!(t.length_mm >= t.radius_mm) || !std::isfinite(t.length_mm)) {
    throw std::invalid_argument("tool: length_mm (cutter plus holder) must be at least the radius, got " +
                                std::to_string(t.length_mm));
  }
  ToolModel m;
  switch (t.kind) {
    case ToolKind::ball: m = ToolModel{0.0, t.radius_mm, t.length_mm, t.radius_mm}; break;
    case ToolKind::flat: m = ToolModel{t.radius_mm, 0.0, t.length_mm, 0.0}; break;
    case ToolKind::bull_nose:
      if (!(t.corner_radius_mm > 0.0) || !(t.corner_radius_mm <= t.radius_mm)) {
        throw std::invalid_argument("tool: bull-nose corner_radius_mm must be in (0, radius_mm], got " +
                                    std::to_string(t.corner_radius_mm));
      }
      m = ToolModel{t.radius_mm - t.corner_radius_mm, t.corner_radius_mm, t.length_mm, t.corner_radius_mm};
      break;
  }
  return m;
}

ToolModel ToolModel::eroded(double depth_mm) const {
  ToolModel m = *this;
  if (m.margin_mm >= depth_mm) {
    m.margin_mm -= depth_mm;
  } else {
    const double rest = depth_mm - m.margin_mm;
    m.margin_mm = 0.0;
    m.a_mm = std::max(0.0, m.a_mm - rest);
    m.z0_mm += rest;
    m.z1_mm -= rest;
  }
  return m;
}

MeshStencil::MeshStencil(const std::vector<TriangleMesh>& bodies, const ToolShape& tool, double plane_z_mm,
                         std::string description, MeshStencilOptions options)
    : MeshStencil(
          [&] {
            std::vector<Triangle> all;
            for (const auto& b : bodies) {
              auto t = triangles_of(b);
              all.insert(all.end(), t.begin(), t.end());
            }
            return all;
          }(),
          ToolModel::from(tool), plane_z_mm, std::move(description), options) {}

MeshStencil::MeshStencil(std::vector<Triangle> triangles, const ToolModel& tool, double plane_z_mm,
                         std::string description, MeshStencilOptions options)
    : bvh_(std::move(triangles)),
      tool_(tool),
      touch_tool_(tool.eroded(kTouchMm)),
      verify_tool_(tool.eroded(0.5 * kTouchMm)),
      start_tools_{tool.eroded(1e-6), tool.eroded(1e-5)},
      plane_z_mm_(plane_z_mm),
      description_(std::move(description)),
      opt_(options),
      id_(g_next_stencil_id.fetch_add(1, std::memory_order_relaxed)) {
  if (!std::isfinite(plane_z_mm)) throw std::invalid_argument("stencil: tooling plane z is not finite");
  if (!(opt_.skin_mm > 0.0) || opt_.max_iterations < 1 || opt_.max_iterations > 32)
    throw std::invalid_argument("stencil: bad options");
}

MeshStencil::NearLeaves MeshStencil::near_leaves(const Eigen::Vector3d& centre, double need_mm) const noexcept {
  constexpr NearLeaves kWholeIndex{nullptr, -1};
  LocalSet& set = t_local;
  if (!opt_.local_sets || set.busy) return kWholeIndex;
  need_mm += kLocalSlackMm;
  const Eigen::Vector3d c(set.centre[0], set.centre[1], set.centre[2]);
  if (set.owner == id_ && (centre - c).norm() + need_mm <= set.radius_mm) return {set.leaves.data(), set.count};
  if (need_mm > kLocalMaxNeedMm) return kWholeIndex;
  const double radius = std::max(kLocalRadiusMm, 2.0 * need_mm);
  const int n =
      bvh_.collect_leaves(StaticCull(opt_.plane_culls, tool_.at(centre), radius), set.leaves.data(), kLocalCapacity);
  if (n < 0) {
    set.owner = 0;
    return kWholeIndex;
  }
  set.owner = id_;
  set.centre = {centre.x(), centre.y(), centre.z()};
  set.radius_mm = radius;
  set.count = n;
  return {set.leaves.data(), set.count};
}

template <typename Cull, typename Leaf>
bool MeshStencil::walk(const Eigen::Vector3d& centre, double need_mm, Cull&& cull, Leaf&& leaf) const noexcept {
  const NearLeaves near = near_leaves(centre, need_mm);
  if (near.count < 0) return bvh_.visit_ordered(cull, leaf);
  t_local.busy = true;
  const bool stopped = bvh_.visit_leaves(near.leaves, near.count, cull, leaf);
  t_local.busy = false;
  return stopped;
}

bool MeshStencil::closer_than(const ToolCore& c, const PointHull& h, double threshold_mm,
                              const Triangle& t) const noexcept {
  // A segment core (a ball end mill) settles a cold test in 1.3 GJK
  // iterations on average: there the seed's plane cost more than it saved
  // (the 1M relief's fixed 1 kHz steps 4-7% slower).
  if (c.a <= 0.0) return tool_closer_than(c, h, threshold_mm);
  // A cylinder core (a flat end mill, or a bull-nose tool) is decided in the
  // plane where that can, which costs less than trying a direction first.
  if (opt_.exact_cylinders) {
    const Verdict v = cylinder_verdict(c, h, threshold_mm);
    if (v != Verdict::undecided) return v == Verdict::yes;
  }
  if (!opt_.warm_directions || (opt_.exact_cylinders && c.margin == 0.0)) return tool_closer_than(c, h, threshold_mm);
  DirectionCache& cache = t_directions;
  if (cache.owner != id_) {
    cache.owner = id_;
    ++cache.generation;
  }
  const auto index = static_cast<std::uint32_t>(&t - bvh_.triangles().data());
  const std::size_t slot = index & (kDirectionSlots - 1);
  Eigen::Vector3d dir = Eigen::Vector3d::Zero();
  if (cache.written[slot] == cache.generation && cache.triangle[slot] == index) {
    const auto& f = cache.direction[slot];
    dir = Eigen::Vector3d(static_cast<double>(f[0]), static_cast<double>(f[1]), static_cast<double>(f[2]));
  }
  const bool below = gjk_distance_below(c, h, threshold_mm + c.margin, &dir);
  if (dir.allFinite()) {
    cache.triangle[slot] = index;
    cache.written[slot] = cache.generation;
    cache.direction[slot] = {static_cast<float>(dir.x()), static_cast<float>(dir.y()), static_cast<float>(dir.z())};
  }
  return below;
}

bool MeshStencil::surface_hit(const Eigen::Vector3d& p, const ToolModel& tool) const noexcept {
  const ToolCore core = tool.at(p);
  const double below = kContactEpsMm;
  const StaticCull cull(opt_.plane_culls, core, below);
  auto leaf = [&](const Triangle& t) {
    return !box_far(core, lo_of(t), hi_of(t), below) && !cull.planes.triangle_far(t, bvh_.plane_of(t)) &&
           closer_than(core, hull_of(t), below, t);
  };
  return walk(p, below, cull, leaf);
}

bool MeshStencil::recent_clear_hit(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const ToolModel& tool) const noexcept {
  const RecentHits& recent = recent_hits(id_);
  if (!opt_.recent_hits || recent.count == 0) return false;
  const ToolModel deep = tool.eroded(kClearHitMm);
  const ToolCore deep_a = deep.at(a), deep_b = deep.at(b);
  const Eigen::Vector3d d = b - a;
  const MovingCore moving(deep_a, d);
  // Most recent triangles a query tries past their box are not met (the
  // tool slides along them a skin away, or has left them), and GJK is
  // dearest on those, the tool being that near. Their own planes pass over
  // many before GJK. Passing one over changes no answer: the walk decides.
  const PlaneCulls planes(opt_.plane_culls, CullAxes{}, deep_a, d, kContactEpsMm);
  for (int i = 0; i < recent.count; ++i) {
    const Triangle& t = bvh_.triangles()[recent.triangle[static_cast<std::size_t>(i)]];
    if (swept_box_far(moving, lo_of(t), hi_of(t), kContactEpsMm)) continue;
    if (planes.triangle_far(t, bvh_.plane_of(t))) continue;
    if (closer_than(deep_b, hull_of(t), kContactEpsMm, t) || closer_than(deep_a, swept_hull_of(t, d), kContactEpsMm, t))
      return true;
  }
  return false;
}

// The tool (`tool`) moving a -> b against one triangle, and against a node,
// as a swept query about what comes within threshold_mm of it tests them.
// The end is tested on its own too: a move tangent to a face makes the
// swept hull flat, where GJK's answer is least accurate (to ~1e-7 mm); the
// static test is well conditioned, and the next step starts there. One walk
// serves both: whatever the swept tool keeps clear of, the tool at the end
// does too, so the swept culls hold for both tests.
class MeshStencil::SweptTest {
 public:
  SweptTest(const MeshStencil& s, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
            const CullAxes& axes, double threshold_mm, bool second_opinion)
      : s_(s),
        core_(tool.at(a)),
        end_(tool.at(b)),
        d_(b - a),
        moving_(core_, d_),
        planes_(s.opt_.plane_culls, axes, core_, d_, threshold_mm),
        end_planes_(s.opt_.plane_culls, axes, end_, Eigen::Vector3d::Zero(), threshold_mm),
        threshold_(threshold_mm),
        second_opinion_(second_opinion) {}
  double need_mm() const { return 0.5 * moving_.d_norm + threshold_; }
  bool node_far(const BvhNode& nd, double& key) const {
    return swept_box_far(moving_, nd.lo, nd.hi, threshold_, &key) || planes_.node_far(nd);
  }
  bool meets(const Triangle& t) const {
    const Eigen::Vector3d lo = lo_of(t), hi = hi_of(t);
    if (swept_box_far(moving_, lo, hi, threshold_)) return false;
    const TrianglePlane& own = s_.bvh_.plane_of(t);
    // What the swept tool keeps clear of along a plane, the tool at the end
    // does too: one plane test serves both.
    if (planes_.triangle_far(t, own)) return false;
    return (!box_far(end_, lo, hi, threshold_) && !end_planes_.triangle_far(t, own) &&
            s_.closer_than(end_, hull_of(t), threshold_, t)) ||
           (s_.closer_than(core_, swept_hull_of(t, d_), threshold_, t) &&
            !(second_opinion_ && leaves_along_separation(core_, t, d_, threshold_)));
  }

 private:
  const MeshStencil& s_;
  ToolCore core_, end_;
  Eigen::Vector3d d_;
  MovingCore moving_;
  PlaneCulls planes_, end_planes_;
  double threshold_;
  bool second_opinion_;
};

bool MeshStencil::swept_hit(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
                            const CullAxes& axes, const Triangle** hit) const noexcept {
  // The recent hits are not tried where the caller asks which triangle was
  // met (the braking guard's check, which goes on to test that triangle):
  // the walk's first hit, and so the rest of that check, would then depend
  // on what came before.
  if (hit == nullptr && recent_clear_hit(a, b, tool)) return true;
  const SweptTest test(*this, a, b, tool, axes, kContactEpsMm, true);
  const Triangle* met = nullptr;
  const bool stopped = walk(
      0.5 * (a + b), test.need_mm(), [&](const BvhNode& nd, double& key) { return test.node_far(nd, key); },
      [&](const Triangle& t) {
        if (!test.meets(t)) return false;
        met = &t;
        return true;
      });
  if (met) {
    remember_hit(recent_hits(id_), static_cast<std::uint32_t>(met - bvh_.triangles().data()));
    if (hit) *hit = met;
  }
  return stopped;
}

bool MeshStencil::gather_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
                              const CullAxes& axes, double reach_mm, NearTriangles& out) const noexcept {
  // Without the second opinion, which only takes hits away.
  const SweptTest test(*this, a, b, tool, axes, reach_mm, false);
  out.count = 0;
  const bool overflow = walk(
      0.5 * (a + b), test.need_mm(), [&](const BvhNode& nd, double& key) { return test.node_far(nd, key); },
      [&](const Triangle& t) {
        if (!test.meets(t)) return false;
        if (out.count == NearTriangles::kCapacity) return true;
        out.t[static_cast<std::size_t>(out.count++)] = &t;
        return false;
      });
  return !overflow;
}

bool MeshStencil::swept_hit_among(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
                                  const CullAxes& axes, const NearTriangles& near) const noexcept {
  const SweptTest test(*this, a, b, tool, axes, kContactEpsMm, true);
  for (int i = 0; i < near.count; ++i) {
    const Triangle& t = *near.t[static_cast<std::size_t>(i)];
    if (test.meets(t)) {
      remember_hit(recent_hits(id_), static_cast<std::uint32_t>(&t - bvh_.triangles().data()));
      return true;
    }
  }
  return false;
}

bool MeshStencil::inside_solid(const Eigen::Vector3d& p) const noexcept {
  // Winding number along a ray: +1 leaving through an outward face, -1
  // entering. Overlapping solids add up, so any non-zero count is inside.
  // Generic directions make grazing an edge or a vertex practically
  // impossible; two rays must agree, a third decides otherwise.
  static constexpr std::array<std::array<double, 3>, 3> kDirs{{{0.2718281828, 0.3141592653, 0.9093372826},
                                                               {-0.5772156649, 0.1414213562, 0.8041138063},
                                                               {0.6931471806, -0.6180339887, -0.3708203932}}};
  auto winding = [&](const Eigen::Vector3d& dir) {
    const Eigen::Vector3d inv = dir.cwiseInverse();
    int w = 0;
    bvh_.visit(
        [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
          double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
          for (int i = 0; i < 3; ++i) {
            double ta = (lo[i] - p[i]) * inv[i];
            double tb = (hi[i] - p[i]) * inv[i];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
          }
          return t0 > t1;
        },
        [&](const Triangle& t) {
          const Eigen::Vector3d e1 = t.b - t.a, e2 = t.c - t.a;
          const Eigen::Vector3d pv = dir.cross(e2);
          const double det = e1.dot(pv);
          if (std::abs(det) < 1e-300) return false;
          const Eigen::Vector3d tv = p - t.a;
          const double u = tv.dot(pv) / det;
          if (u < 0.0 || u > 1.0) return false;
          const Eigen::Vector3d qv = tv.cross(e1);
          const double v = dir.dot(qv) / det;
          if (v < 0.0 || u + v > 1.0) return false;
          if (e2.dot(qv) / det <= 0.0) return false;
          w += det > 0.0 ? -1 : 1;  // det > 0: the ray meets the front (outer) side: entering
          return false;
        });
    return w;
  };
  const auto dir = [](int i) {
    return Eigen::Vector3d(kDirs[static_cast<std::size_t>(i)][0], kDirs[static_cast<std::size_t>(i)][1],
                           kDirs[static_cast<std::size_t>(i)][2])
        .normalized();
  };
  const bool i0 = winding(dir(0)) != 0;
  const bool i1 = winding(dir(1)) != 0;
  if (i0 == i1) return i0;
  return winding(dir(2)) != 0;
}

Eigen::Vector3d MeshStencil::core_middle(const Eigen::Vector3d& tip) const noexcept {
  return Eigen::Vector3d(tip.x(), tip.y(), tip.z() + 0.5 * (touch_tool_.z0_mm + touch_tool_.z1_mm));
}

bool MeshStencil::collides(const MachinePoint& p_M) const noexcept {
  if (!p_M.all_finite()) return true;
  if (p_M.z() < plane_z_mm_ - kTouchMm) return true;
  if (bvh_.empty()) return false;
  if (surface_hit(p_M.v, touch_tool_)) return true;
  // Touching no surface: the tool is wholly outside or wholly inside a solid.
  // Ask at the middle of the core, which is then off every surface (the tip
  // itself may lie exactly on a face the tool merely touches).
  return inside_solid(core_middle(p_M.v));
}

const ToolModel* MeshStencil::start_tool_at(const Eigen::Vector3d& p) const noexcept {
  for (const ToolModel& t : start_tools_) {
    if (!surface_hit(p, t)) return &t;
  }
  return nullptr;
}

bool MeshStencil::sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept {
  if (!a_M.all_finite() || !b_M.all_finite()) return true;
  if (std::min(a_M.z(), b_M.z()) < plane_z_mm_ - kTouchMm) return true;
  if (bvh_.empty()) return false;
  // A move that even the loosest start tool, shrunk once more, clearly
  // meets on a recent hit is refused whichever way the checks below go:
  // each of them would find a hit.
  if (recent_clear_hit(a_M.v, b_M.v, start_tools_.back())) return true;
  // The sweeps cull along the last search's contact normals (LastNormals):
  // on the 1M relief at 1 kHz, 2.2% fewer of a ball's instructions and 2.6%
  // of a flat end mill's, the same answers.
  const CullAxes axes = last_normals(id_);
  // A start inside the touch margin (where a braking step can land: it lies
  // inside a sweep an earlier step verified, and GJK on that sweep's hull is
  // only good to about 1e-10 mm) is judged with the start tool nearest_free()
  // searches from there, or every move would be refused and the tool would
  // stand still for good. The search's stops bring the tool back outside
  // the margin.
  const Triangle* hit = nullptr;
  if (swept_hit(a_M.v, b_M.v, touch_tool_, axes, &hit)) {
    // Most moves the braking guard refuses run well into the part: the
    // loosest start tool meets the same triangle, so whichever tool the
    // start takes, the move is refused, without a walk for the start.
    const ToolCore deep_a = start_tools_.back().at(a_M.v), deep_b = start_tools_.back().at(b_M.v);
    if (hit == nullptr || tool_closer_than(deep_b, hull_of(*hit), kContactEpsMm, opt_.exact_cylinders) ||
        tool_closer_than(deep_a, swept_hull_of(*hit, b_M.v - a_M.v), kContactEpsMm, opt_.exact_cylinders))
      return true;
    if (!surface_hit(a_M.v, touch_tool_)) return true;
    const ToolModel* loose = start_tool_at(a_M.v);
    if (loose == nullptr || swept_hit(a_M.v, b_M.v, *loose, axes)) return true;
  }
  // A connected swept volume that meets no surface lies wholly inside or
  // wholly outside: the start decides.
  return inside_solid(core_middle(a_M.v));
}

double MeshStencil::clearance_mm(const MachinePoint& p_M, double max_mm) const noexcept {
  const ToolCore core = tool_.at(p_M.v);
  double best = max_mm;
  bvh_.visit([&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) { return box_far(core, lo, hi, best); },
             [&](const Triangle& t) {
               if (box_far(core, lo_of(t), hi_of(t), best)) return false;
               best = std::min(best, std::max(0.0, tool_distance(core, hull_of(t))));
               return best <= 0.0;
             });
  return best;
}

double MeshStencil::first_contact(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const SearchTools& tools,
                                  Eigen::Vector3d& normal, const Triangle*& hit, const CullAxes& axes) const noexcept {
  hit = nullptr;
  // Only what the move would really penetrate (beyond the touch tolerance)
  // stops it: sliding along a face, or onto the next facet of the same flat
  // face, never does. A stopping contact leaves the tool `rest` away, or
  // half its present distance when it starts closer than that.
  const double rest = 1.5 * opt_.skin_mm;
  const Eigen::Vector3d d = b - a;
  double lam_min = 1.0;
  // The tooling plane: the tip may not go below it.
  if (b.z() < plane_z_mm_ - kTouchMm && d.z() < 0.0) {
    const double gap = a.z() - plane_z_mm_;
    const double stop = std::min(rest, 0.5 * std::max(gap, 0.0));
    const double lam = std::clamp((gap - stop) / -d.z(), 0.0, 1.0);
    if (lam < lam_min) {
      lam_min = lam;
      normal = Eigen::Vector3d::UnitZ();
    }
  }
  // Candidates are judged with the tool the final check uses (the
  // verification tool, stricter than collides()), so the search never
  // settles where that check would refuse it.
  const ToolCore touch_a = tools.judge->at(a);
  const ToolCore tool_a = tools.advance->at(a);
  const MovingCore moving(touch_a, d);
  const double dn = moving.d_norm;
  const PlaneCulls planes(opt_.plane_culls, axes, touch_a, d, kContactEpsMm);
  // Once a contact is known at lam_min, only what comes within `reach` of
  // the tool before it can stop the move sooner (an advancement ends at most
  // `reach` short of the touch), so the search narrows to the shorter move.
  const double reach = (1.0 + kStopSlack) * rest;
  // The tool moved only up to the contact known, made again when it narrows.
  MovingCore shorter(tool_a, d);
  double shorter_lam = 1.0;
  auto far = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    if (swept_box_far(moving, lo, hi, kContactEpsMm)) return true;
    if (!(lam_min < 1.0)) return false;
    if (shorter_lam != lam_min) {
      shorter = MovingCore(tool_a, lam_min * d);
      shorter_lam = lam_min;
    }
    return swept_box_far(shorter, lo, hi, reach);
  };
  // The plane culls of the shorter move, along the contact normals and the
  // normal of the contact found: on a convex surface its tangent plane has
  // the neighbourhood below it, beyond reach of the tool moved only up to
  // the contact. A flat end mill's bottom, moved into the surface, sweeps
  // through hundreds of facets of the 1M relief, and each was otherwise
  // ruled out by a GJK test. Made again whenever a contact narrows the move.
  PlaneCulls narrowed(false, axes, tool_a, d, reach);
  double narrowed_lam = 1.0;
  auto narrowed_culls = [&]() -> const PlaneCulls& {
    if (narrowed_lam != lam_min) {
      CullAxes with_contact = axes;
      if (with_contact.count < static_cast<int>(with_contact.n.size()))
        with_contact.n[static_cast<std::size_t>(with_contact.count++)] = normal;
      narrowed = PlaneCulls(opt_.plane_culls, with_contact, tool_a, lam_min * d, reach);
      narrowed_lam = lam_min;
    }
    return narrowed;
  };
  // Nearest boxes first: the contact found there narrows the search early.
  const SweptAxis standing(tool_a);
  auto cull = [&](const BvhNode& nd, double& key) {
    if (far(nd.lo, nd.hi) || planes.node_far(nd)) return true;
    if (lam_min < 1.0 && narrowed_culls().node_far(nd)) return true;
    key = box_gap2(standing, nd.lo, nd.hi);
    return false;
  };
  auto leaf = [&](const Triangle& t) {
    const TrianglePlane& own = bvh_.plane_of(t);
    if (far(lo_of(t), hi_of(t)) || planes.triangle_far(t, own)) return false;
    if (lam_min < 1.0 && narrowed_culls().triangle_far(t, own)) return false;
    // Met on this move, but no sooner than the contact already known
    // when the move up to it keeps `reach` away: one swept test instead
    // of the advancement below. Once a contact is known this shorter test
    // rejects most triangles, so it goes first.
    if (lam_min < 1.0 && !closer_than(tool_a, swept_hull_of(t, lam_min * d), reach, t)) return false;
    if (!closer_than(touch_a, swept_hull_of(t, d), kContactEpsMm, t)) return false;
    // Conservative advancement: the distance is convex along a straight
    // translation, so stepping by distance / approach-rate never passes
    // the contact.
    const PointHull h = hull_of(t);
    double lam = 0.0;
    double stop = rest;
    Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
    // Each run starts from the last one's simplex: the tool has moved a
    // little past the same triangle.
    GjkSimplex simplex;
    for (int k = 0; k < 24; ++k) {
      const ToolCore c = tools.advance->at(a + lam * d);
      // Exact only near the stop. Further out the run ends early, and its
      // separating plane, which holds whatever the run's accuracy, bounds
      // the step: moved by s, the tool stays at least f_plane - s . n from
      // the triangle. Near the stop (or where GJK stalled, when its plane
      // can be far below the distance) the step is the distance's, as for a
      // converged run.
      double f = 0.0, f_plane = 0.0;
      if (opt_.exact_distances && cylinder_triangle_distance(c, t.a, t.b, t.c, own.n, f, n)) {
        // A flat end mill's distance and normal in closed form (on the
        // face, or on an edge), where GJK took three runs of some ten
        // iterations a triangle circling the rim, 47% of the step.
        f_plane = f;
      } else {
        const double floor_mm = c.margin + (k == 0 ? rest : stop);
        const GjkResult g = gjk_distance_near(c, h, simplex, floor_mm, kAdvanceSlack, kAdvanceTolMm);
        f = g.distance - c.margin;
        f_plane = g.lower - c.margin;
        n = contact_normal(c, h, g, t);
      }
      if (k == 0) stop = std::min(rest, 0.5 * std::max(f, 0.0));
      if (c.margin == 0.0) n = snapped_normal(n, c, t, own);
      // The distance is convex along the move: once it is not
      // decreasing it never will, so this triangle is never met.
      // A move projected onto a contact plane keeps a rounding-level
      // approach rate; below 1e-9 mm over the whole move it is tangent.
      // A tangent move may not carry a touching start below half the
      // touch tolerance: f(1) >= f(0) - rate by convexity.
      const double rate = -d.dot(n);
      if (rate <= 0.0 || (rate <= 1e-9 && f - rate >= -0.25 * kTouchMm)) {
        lam = 1.0;
        break;
      }
      if (f <= (1.0 + kStopSlack) * stop) break;
      // Near the stop the run is exact to its tolerance, and the distance
      // is at least f less that: a step by f itself could carry a start
      // that close to the surface up to 1e-9 mm past it.
      const double ahead = (f_plane > stop ? f_plane : f - kAdvanceTolMm) - stop;
      if (!(ahead > 0.0)) break;
      lam += ahead / rate;
      if (lam >= 1.0) {
        lam = 1.0;
        break;
      }
      // An advancement only grows: past the contact known, this triangle
      // cannot stop the move sooner.
      if (lam > lam_min) return false;
    }
    // Triangles that share the edge or vertex met stop the move at the same
    // fraction; the first in the index wins, so the answer does not depend
    // on the order the walk met them in (the plane, met first, keeps a tie).
    if (lam < lam_min || (lam == lam_min && hit != nullptr && &t < hit)) {
      lam_min = lam;
      normal = n;
      hit = &t;
    }
    return false;
  };
  walk(0.5 * (a + b), 0.5 * dn + kContactEpsMm, cull, leaf);
  // The contact is where the next queries (the check of the chord, the
  // lift, the braking guard) are likely to meet the part.
  if (hit) remember_hit(recent_hits(id_), static_cast<std::uint32_t>(hit - bvh_.triangles().data()));
  return lam_min;
}

Status MeshStencil::nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                                 MachinePoint& out_M) const noexcept {
  if (!from_M.all_finite() || !target_M.all_finite()) return Status::non_finite_input;
  const Eigen::Vector3d from = from_M.v;
  const Eigen::Vector3d target = target_M.v;
  // The start is accepted up to 1e-5 mm of overlap: results are verified
  // with a margin, but GJK near flat (tangent) configurations is only good
  // to ~1e-7 mm, and refusing a start that close would freeze the tool.
  if (from.z() < plane_z_mm_ - kTouchMm) return Status::infeasible;
  // A target the straight move reaches freely is the answer, by the test
  // sweep_collides() makes. The search below judges with the stricter
  // verification tool, and a move that passes the surface between the two
  // margins (a flat end mill rising off a rim it touches) would be refused
  // there, leaving the tool where it was. It comes before the start's own
  // check, which only picks the search's tools: a start that overlaps even
  // the loosest start tool (1e-5 mm inside the real one) meets something on
  // every move from it, far beyond GJK's error, so that check would refuse
  // no move this one lets through.
  if (target.z() >= plane_z_mm_ - kTouchMm && !swept_hit(from, target, touch_tool_)) {
    out_M = target_M;
    return Status::ok;
  }
  // A start that collides() accepts may still lie inside the verification
  // margin: a step the analysis takes off the verified chord (a braking step,
  // a velocity change the acceleration limit scaled) is checked by
  // sweep_collides() alone. Searched with the verification tool, every move
  // from there would stop at once and the tool would stay put for good, so
  // such a start is searched with the loosest tool that is free there; the
  // search's stops, a skin away, bring the tool back outside the margin.
  SearchTools tools{&verify_tool_, &tool_};
  if (surface_hit(from, verify_tool_)) {
    if (!surface_hit(from, touch_tool_)) {
      tools = SearchTools{&touch_tool_, &touch_tool_};
    } else if (const ToolModel* loose = start_tool_at(from)) {
      tools = SearchTools{loose, loose};
    } else {
      return Status::infeasible;
    }
  }
  Eigen::Vector3d x = from;
  Eigen::Vector3d goal = target;
  // Contacts met so far: a normal and what it belongs to (a triangle, or the
  // plane when null). Only contacts still touching the tool constrain the
  // next move: on a curved (finely faceted) surface old facets fall away, in
  // a concave corner both walls stay.
  std::array<Eigen::Vector3d, 3> normals{};
  std::array<const Triangle*, 3> owners{};
  int nn = 0;
  const double active_mm = 4.0 * opt_.skin_mm;
  // Where each pass ended, for the straight-move check below.
  std::array<Eigen::Vector3d, 33> waypoints{};
  int nw = 0;
  // The first contact's normal: with the last ones it tells how far the
  // surface turned under the move, which sizes the lift below.
  Eigen::Vector3d first_normal = Eigen::Vector3d::Zero();
  auto still_touching = [&](const Eigen::Vector3d& at, const Triangle* owner) {
    return owner ? tool_closer_than(tool_.at(at), hull_of(*owner), active_mm, opt_.exact_cylinders)
                 : at.z() - plane_z_mm_ <= active_mm;
  };
  for (int it = 0; it < opt_.max_iterations; ++it) {
    if ((goal - x).squaredNorm() < 1e-24) break;
    Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
    const Triangle* owner = nullptr;
    // Each pass culls along the normals of the contacts it keeps.
    const double lam = first_contact(x, goal, tools, n, owner, axes_of(normals, nn));
    const bool reached = lam >= 1.0;
    x = reached ? goal : Eigen::Vector3d(x + lam * (goal - x));
    if (nw < static_cast<int>(waypoints.size())) waypoints[static_cast<std::size_t>(nw++)] = x;
    if (reached && goal == target) break;
    // Contacts still touching the tool stay; a new one joins them.
    int kept = 0;
    for (int i = 0; i < nn; ++i) {
      const auto si = static_cast<std::size_t>(i);
      const bool same = !reached && owners[si] == owner;
      if (!same && kept < (reached ? 3 : 2) && still_touching(x, owners[si])) {
        normals[static_cast<std::size_t>(kept)] = normals[si];
        owners[static_cast<std::size_t>(kept)] = owners[si];
        ++kept;
      }
    }
    if (!reached) {
      if (first_normal.squaredNorm() == 0.0) first_normal = n;
      normals[static_cast<std::size_t>(kept)] = n;
      owners[static_cast<std::size_t>(kept)] = owner;
      ++kept;
    }
    nn = kept;
    // On a curved surface the projection onto the contact planes lands off
    // the surface: the next pass heads for the target again from there and
    // meets the surface nearer the true foot point.
    goal = project_onto_cone(target, x, normals, nn);
    if ((goal - x).squaredNorm() < 1e-18) break;
  }
  // The search moved along free straight pieces; the machine moves straight
  // from `from`, so that move must be free too. On a convex surface the
  // chord dips in by its sagitta: lift the end off the surface along the
  // contact normal just enough, or stop at the chord's first contact, or at
  // an earlier pass's end, whichever is nearest the target.
  // The queries below cull along the contacts' normals and the lift's
  // direction, their mean.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (int i = 0; i < nn; ++i) up += normals[static_cast<std::size_t>(i)];
  CullAxes axes = axes_of(normals, nn);
  const bool has_up = up.squaredNorm() > 1e-12;
  if (has_up) up.normalize();
  if (has_up && nn > 1) axes.n[static_cast<std::size_t>(axes.count++)] = up;
  if (swept_hit(from, x, *tools.judge, axes)) {
    bool have_best = false;
    Eigen::Vector3d best = from;
    if (has_up) {
      // Each lift is a swept query, and most of them clear: a whole walk
      // each, some 10 us in a ball's slowest steps at 1M triangles. Lowering
      // the end by dh moves every point of the chord by at most dh, so what a
      // lift of h or less can meet comes within h of the tool on the chord
      // lifted by h: gathered once, with a margin above GJK's error, the
      // lifts below it are tested on those triangles alone, with the same
      // tests, so with the same answers.
      // A higher lift gathers again; one whose triangles overflow the list
      // walks, and so does any lift as high, whose would overflow too.
      NearTriangles near;
      double near_mm = -1.0;  // the lift `near` holds every triangle for
      double overflow_mm = opt_.near_lifts ? std::numeric_limits<double>::infinity() : 0.0;
      auto clear = [&](double h) {
        const Eigen::Vector3d end = x + h * up;
        if (!(h <= near_mm) && h < overflow_mm) {
          if (gather_near(from, end, *tools.judge, axes, h + kNearSlackMm, near)) {
            near_mm = h;
          } else {
            near_mm = -1.0;
            overflow_mm = h;
          }
        }
        return h <= near_mm ? !swept_hit_among(from, end, *tools.judge, axes, near)
                            : !swept_hit(from, end, *tools.judge, axes);
      };
      const double reach = (x - from).norm();
      // First guess: over an arc that turns by the angle between the first
      // and the last contact normals, a chord of `reach` dips by its
      // sagitta s = reach * angle / 8 (small angles), and it leaves the
      // start along the surface only if the end rises by 4 s: a lift of the
      // end by h raises the chord at fraction t by t h, against a dip of
      // 4 s t (1 - t). It only saves doublings: the bracket below decides.
      const double turn =
          first_normal.squaredNorm() > 0.0 ? std::acos(std::clamp(first_normal.dot(up), -1.0, 1.0)) : 0.0;
      double lo = 0.0, hi = std::max(1e-6, 0.5 * reach * turn);
      bool ok = clear(hi);
      while (!ok && hi < 0.25 * reach + 1e-6) {
        lo = hi;
        hi *= 2.0;
        ok = clear(hi);
      }
      if (ok) {
        // Refined until the bracket is a quarter of the lift (so the lift is
        // at most a third above the least that clears), at most four
        // halvings, and no finer than the skin the search's own stops keep
        // from the surface. Each halving is a swept query, and finer buys
        // little: a start a skin off the surface lets the chord dip only a
        // little below its tangent leave, so the least lift is not far
        // below the first guess.
        for (int k = 0; k < 4 && hi - lo > std::max(opt_.skin_mm, kLiftRefine * hi); ++k) {
          const double mid = 0.5 * (lo + hi);
          (clear(mid) ? hi : lo) = mid;
        }
        best = x + hi * up;
        have_best = true;
      }
    }
    // The chord's first contact: a point of the chord, so it can be nearer
    // the target than the lifted end only when the chord passes nearer, and
    // only where it lies past l1, the fraction at which the chord first
    // comes that near. The search along the chord stops short of the first
    // triangle the chord meets (a move tangent to a face aside, which it
    // lets pass), so a chord that meets one before l1 settles it: a boolean
    // check up to l1 ends at the first triangle it meets, far more cheaply
    // than the search. On the 1M relief the search ran in two fifths of the
    // fixed contact steps, and its stop won in 3 of 1500.
    const Eigen::Vector3d chord = x - from;
    const double cc = std::max(chord.squaredNorm(), 1e-300);
    const double along = std::clamp(chord.dot(target - from) / cc, 0.0, 1.0);
    const double chord_gap2 = (from + along * chord - target).squaredNorm();
    const double best_gap2 = (best - target).squaredNorm();
    bool search_chord = !have_best || best_gap2 > chord_gap2;
    if (search_chord && have_best) {
      // The smaller root of |from + l chord - target|^2 = best_gap2, for a
      // start farther from the target than the answer in hand.
      const Eigen::Vector3d r = from - target;
      const double b = r.dot(chord), c0 = r.squaredNorm() - best_gap2;
      if (c0 > 0.0) {
        const double l1 = (-b - std::sqrt(std::max(0.0, b * b - cc * c0))) / cc;
        search_chord = !(l1 > 0.0 && swept_hit(from, from + l1 * chord, *tools.judge, axes));
      }
    }
    if (search_chord) {
      Eigen::Vector3d n;
      const Triangle* owner = nullptr;
      const double lam = first_contact(from, x, tools, n, owner, axes);
      Eigen::Vector3d stop = from + lam * chord;
      if (swept_hit(from, stop, *tools.judge, axes)) stop = from;
      if (!have_best || (stop - target).squaredNorm() <= best_gap2) best = stop;
    }
    // An earlier pass may have ended where a straight move still reaches
    // (the first slide on a contact plane always does on a convex surface).
    for (int i = nw - 2; i >= 0; --i) {
      const Eigen::Vector3d& q = waypoints[static_cast<std::size_t>(i)];
      if ((q - target).squaredNorm() >= (best - target).squaredNorm()) continue;
      if (!swept_hit(from, q, *tools.judge, axes)) {
        best = q;
        break;
      }
    }
    x = best;
  }
  // Kept for the braking guard's sweeps (LastNormals).
  t_last_normals.owner = id_;
  t_last_normals.count = nn;
  for (int i = 0; i < nn; ++i) {
    const Eigen::Vector3d& ni = normals[static_cast<std::size_t>(i)];
    t_last_normals.n[static_cast<std::size_t>(i)] = {ni.x(), ni.y(), ni.z()};
  }
  out_M = MachinePoint(x);
  return Status::ok;
}

}  // namespace telemill::mesh
