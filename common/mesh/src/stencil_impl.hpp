#pragma once
// The mesh stencil's implementation, shared by the files that define its
// queries: mesh_stencil.cpp (the point queries, the sweeps' judgement),
// swept_queries.cpp, first_contact.cpp and nearest_free.cpp.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "convex/tool_core.hpp"
#include "culls.hpp"
#include "narrow_phase.hpp"
#include "stencil_tuning.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "telemill/mesh/triangle_bvh.hpp"
#include "thread_caches.hpp"

namespace telemill::mesh {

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
// is only approached, and without this slack a run would end by rounding
// or after all 24 steps.
constexpr double kStopSlack = 0.25;
// The advancement's GJK runs are exact to this near the stop.
constexpr double kAdvanceTolMm = 1e-9;

// The tool standing with its tip at `tip`.
inline ToolCore core_at(const ToolModel& t, const Eigen::Vector3d& tip) {
  return ToolCore{Eigen::Vector2d(tip.x(), tip.y()), tip.z() + t.z0_mm, tip.z() + t.z1_mm, t.a_mm, t.margin_mm};
}

class StencilImpl {
 public:
  StencilImpl(std::vector<Triangle> triangles, const ToolModel& tool, double plane_z_mm, std::string description,
              MeshStencilOptions options, const StencilTuning& tuning);

  bool collides(const MachinePoint& p_M) const noexcept;
  bool sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept;
  Status nearest_free(const MachinePoint& from_M, const MachinePoint& target_M, MachinePoint& out_M) const noexcept;
  double clearance_mm(const MachinePoint& p_M, double max_mm) const noexcept;
  bool inside_solid(const Eigen::Vector3d& p) const noexcept;

  const std::string& description() const { return description_; }
  const TriangleBvh& bvh() const { return bvh_; }
  const ToolModel& tool() const { return tool_; }
  double plane_z_mm() const { return plane_z_mm_; }
  const MeshStencilOptions& options() const { return opt_; }

 private:
  // Overlap of the tool, shrunk by the touch tolerance, with any triangle.
  bool surface_hit(const Eigen::Vector3d& p, const ToolModel& tool) const noexcept;
  // The first of start_tools_ free at p, or null.
  const ToolModel* start_tool_at(const Eigen::Vector3d& p) const noexcept;
  // A point inside the tool, off every surface the tool does not overlap.
  Eigen::Vector3d core_middle(const Eigen::Vector3d& tip) const noexcept;
  // The leaves holding every triangle a query can meet whose tool, grown by
  // the query's threshold, keeps within need_mm of where it stands at
  // centre: this thread's local set (gathered again when the query leaves
  // it), or null with count -1, to walk the whole index.
  struct NearLeaves {
    const std::uint32_t* leaves;
    int count;
  };
  NearLeaves near_leaves(const Eigen::Vector3d& centre, double need_mm) const noexcept;
  // visit_ordered() over the near leaves, or over the whole index.
  template <typename Cull, typename Leaf>
  bool walk(const Eigen::Vector3d& centre, double need_mm, Cull&& cull, Leaf&& leaf) const noexcept;
  // tool_closer_than() for triangle t of the index, trying first the plane of
  // this thread's last direction for t (StencilTuning::warm_directions).
  bool closer_than(const ToolCore& c, const PointHull& h, double threshold_mm, const Triangle& t) const noexcept;
  // Whether the tool, shrunk by a margin far above GJK's error, meets on the
  // move one of the triangles this thread's recent swept queries met: then
  // every exact test of the move meets something.
  bool recent_clear_hit(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool) const noexcept;
  // `hit`, when given, gets the triangle met.
  bool swept_hit(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool, const CullAxes& axes = {},
                 const Triangle** hit = nullptr) const noexcept;
  // The tests of one swept query, triangle by triangle (defined with it).
  class SweptTest;
  // The triangles the tool moving a -> b comes within reach_mm of, into
  // `out`: all that a swept query can meet whose swept tool lies within
  // reach_mm, less its threshold and GJK's error, of this one's. False when
  // there are more than it holds.
  struct NearTriangles {
    static constexpr int kCapacity = 256;
    std::array<const Triangle*, kCapacity> t;  // only [0, count) is ever read: not cleared in the loop
    int count{0};
  };
  bool gather_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool, const CullAxes& axes,
                   double reach_mm, NearTriangles& out) const noexcept;
  // swept_hit() for a move whose near triangles `near` holds, without a walk.
  bool swept_hit_among(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool, const CullAxes& axes,
                       const NearTriangles& near) const noexcept;
  // The tools one search uses: `judge` decides what a move meets and checks
  // the results, `advance` measures the distances that stop a move.
  struct SearchTools {
    const ToolModel* judge;
    const ToolModel* advance;
  };
  // First contact along a -> b: fraction of the move that is free and the
  // contact normal there (C-space, pointing away from the obstacle).
  // `hit` is the triangle met (null for the plane or no contact).
  double first_contact(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const SearchTools& tools,
                       Eigen::Vector3d& normal, const Triangle*& hit, const CullAxes& axes = {}) const noexcept;

  TriangleBvh bvh_;
  ToolModel tool_;
  ToolModel touch_tool_;   // collides(): shrunk by the touch tolerance
  ToolModel verify_tool_;  // remediation results: shrunk by half of it, a margin against rounding
  // A start inside the touch margin is searched, and its sweeps judged, with
  // the first of these free there: shrunk by 1e-6 mm, then by 1e-5 mm. A
  // braking step lands inside a sweep judged with the first, so it can
  // graze that tool's own margin; the second keeps the tool moving from
  // there. Both are far below the 1 um the remediation promises.
  std::array<ToolModel, 2> start_tools_;
  double plane_z_mm_;
  std::string description_;
  MeshStencilOptions opt_;
  StencilTuning tune_;
  std::uint64_t id_;  // tells this stencil's cache entries from another's, even at the same address
};

template <typename Cull, typename Leaf>
inline bool StencilImpl::walk(const Eigen::Vector3d& centre, double need_mm, Cull&& cull, Leaf&& leaf) const noexcept {
  const NearLeaves near = near_leaves(centre, need_mm);
  if (near.count < 0) return bvh_.visit_ordered(cull, leaf);
  LocalSet& local = thread_caches().local;
  local.busy = true;
  const bool stopped = bvh_.visit_leaves(near.leaves, near.count, cull, leaf);
  local.busy = false;
  return stopped;
}

inline bool StencilImpl::closer_than(const ToolCore& c, const PointHull& h, double threshold_mm,
                                     const Triangle& t) const noexcept {
  // A segment core (a ball end mill) settles a cold test in about one GJK
  // iteration: there the seed's plane costs more than it saves.
  if (c.a <= 0.0) return tool_closer_than(c, h, threshold_mm);
  // A cylinder core (a flat end mill, or a bull-nose tool) is decided in the
  // plane where that can, which costs less than trying a direction first.
  if (tune_.exact_cylinders) {
    const Verdict v = cylinder_verdict(c, h, threshold_mm);
    if (v != Verdict::undecided) return v == Verdict::yes;
  }
  if (!tune_.warm_directions || (tune_.exact_cylinders && c.margin == 0.0)) return tool_closer_than(c, h, threshold_mm);
  DirectionCache& cache = thread_caches().directions;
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

}  // namespace telemill::mesh
