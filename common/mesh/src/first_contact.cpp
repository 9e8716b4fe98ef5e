// The first contact along a move: the fraction of it that is free, by
// conservative advancement on the exact tool-triangle distance.
#include <algorithm>

#include "stencil_impl.hpp"

namespace telemill::mesh {

double StencilImpl::first_contact(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const SearchTools& tools,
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
  const ToolCore touch_a = core_at(*tools.judge, a);
  const ToolCore tool_a = core_at(*tools.advance, a);
  const MovingCore moving(touch_a, d);
  const double dn = moving.d_norm;
  const PlaneCulls planes(tune_.plane_culls, axes, touch_a, d, kContactEpsMm);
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
  // the contact. A flat end mill's bottom, moved into a finely faceted
  // surface, sweeps through many facets, each otherwise ruled out by a GJK
  // test. Made again whenever a contact narrows the move.
  PlaneCulls narrowed(false, axes, tool_a, d, reach);
  double narrowed_lam = 1.0;
  auto narrowed_culls = [&]() -> const PlaneCulls& {
    if (narrowed_lam != lam_min) {
      CullAxes with_contact = axes;
      if (with_contact.count < static_cast<int>(with_contact.n.size()))
        with_contact.n[static_cast<std::size_t>(with_contact.count++)] = normal;
      narrowed = PlaneCulls(tune_.plane_culls, with_contact, tool_a, lam_min * d, reach);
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
      const ToolCore c = core_at(*tools.advance, a + lam * d);
      // Exact only near the stop. Further out the run ends early, and its
      // separating plane, which holds whatever the run's accuracy, bounds
      // the step: moved by s, the tool stays at least f_plane - s . n from
      // the triangle. Near the stop (or where GJK stalled, when its plane
      // can be far below the distance) the step is the distance's, as for a
      // converged run.
      double f = 0.0, f_plane = 0.0;
      if (tune_.exact_distances && cylinder_triangle_distance(c, t.a, t.b, t.c, own.n, f, n)) {
        // A flat end mill's distance and normal in closed form (on the
        // face, or on an edge), where GJK's runs circle the rim.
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

}  // namespace telemill::mesh
