// Remediation: the free point nearest the target that the tool reaches by a
// straight free move from where it is.
#include <algorithm>
#include <cmath>
#include <limits>

#include "stencil_impl.hpp"

namespace telemill::mesh {
namespace {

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

}  // namespace

Status StencilImpl::nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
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
    return owner ? tool_closer_than(core_at(tool_, at), hull_of(*owner), active_mm, tune_.exact_cylinders)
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
      // each, with every GJK test it holds. Lowering
      // the end by dh moves every point of the chord by at most dh, so what a
      // lift of h or less can meet comes within h of the tool on the chord
      // lifted by h: gathered once, with a margin above GJK's error, the
      // lifts below it are tested on those triangles alone, with the same
      // tests, so with the same answers.
      // A higher lift gathers again; one whose triangles overflow the list
      // walks, and so does any lift as high, whose would overflow too.
      NearTriangles near;
      double near_mm = -1.0;  // the lift `near` holds every triangle for
      double overflow_mm = tune_.near_lifts ? std::numeric_limits<double>::infinity() : 0.0;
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
    // than the search, whose stop rarely wins.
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
  LastNormals& last = thread_caches().last_normals;
  last.owner = id_;
  last.count = nn;
  for (int i = 0; i < nn; ++i) {
    const Eigen::Vector3d& ni = normals[static_cast<std::size_t>(i)];
    last.n[static_cast<std::size_t>(i)] = {ni.x(), ni.y(), ni.z()};
  }
  out_M = MachinePoint(x);
  return Status::ok;
}

}  // namespace telemill::mesh
