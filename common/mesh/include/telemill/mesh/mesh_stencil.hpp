#pragma once
// A stencil made of triangle-mesh solids (the part and its fixtures), the
// tooling-protection plane, and the tool's real shape including its holder.
//
// Remediation needs no penetration depth: the virtual tool is always free, so
// the search starts there (the previous tool) and moves toward the target by
// exact swept tests: the first contact along a move is found by conservative
// advancement on the exact tool-triangle distance (GJK), the move is then
// projected onto the contact planes met so far (as a proxy / god-object
// does), and the process repeats. A thin wall is never crossed because no
// move of the search ever passes through anything. See docs/mesh.md.

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "telemill/core/scenes.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/mesh/convex.hpp"
#include "telemill/mesh/triangle_bvh.hpp"

namespace telemill::mesh {

// The tool as a core cylinder grown by a ball, relative to the tip.
struct ToolModel {
  double a_mm{0.0};       // core cylinder radius (0: a segment)
  double z0_mm{0.0};      // core from tip + z0 ...
  double z1_mm{0.0};      // ... to tip + z1
  double margin_mm{0.0};  // ball grown around the core

  static ToolModel from(const ToolShape& tool);  // throws std::invalid_argument on a bad shape
  ToolCore at(const Eigen::Vector3d& tip) const {
    return ToolCore{Eigen::Vector2d(tip.x(), tip.y()), tip.z() + z0_mm, tip.z() + z1_mm, a_mm, margin_mm};
  }
  // The same tool shrunk by depth on every side: a point of the part at least
  // `depth` inside the real tool is inside the shrunk tool. Used to measure
  // penetration in tests.
  ToolModel eroded(double depth_mm) const;
};

struct MeshStencilOptions {
  // Clearance the remediation leaves between tool and part, mm. Far below any
  // chordal error, far above the 1e-9 mm tolerance of the distance.
  double skin_mm{2e-5};
  int max_iterations{16};
  // Cull by planes (node slabs, triangle planes, contact normals) beside the
  // boxes. They change no answer, only the cost; off only so that tests can
  // show that.
  bool plane_culls{true};
  // Let the queries of one analysis step share one walk of the index: the
  // leaves near the tool, kept per thread and reused while a query's moves
  // stay inside them. It changes no answer, only the cost; off only so that
  // tests can show that.
  bool local_sets{true};
  // Try first, in each boolean GJK test on a triangle, the plane of the
  // separation direction this thread's last test on it left: where the tool
  // has hardly moved, that plane settles the test at once. For tools with a cylinder core (flat
  // end mill, bull-nose), whose cold runs circle the rim. It changes no
  // answer, only the cost (a direction's plane decides only where every run
  // would agree); off only so that tests can show that.
  bool warm_directions{true};
  // Try first, in each boolean swept query, the triangles this thread's
  // recent swept queries met: a move the tool clearly meets on one of them
  // is settled without a walk. It changes no answer, only the cost; off
  // only so that tests can show that.
  bool recent_hits{true};
  // Test the lifts of a search's end (which free its straight move from the
  // start) on the triangles one walk gathered for the largest lift tried,
  // instead of walking the index for each. It changes no answer, only the
  // cost; off only so that tests can show that.
  bool near_lifts{true};
  // Decide a flat end mill's boolean tests in the plane (cylinder_within),
  // where GJK circles the cylinder's rim, and a bull-nose tool's where they
  // can be (against its side and its flat end). The plane's answer is
  // exact, and GJK's is good to 1e-9 mm (some 1e-7 on a rim, or on the flat
  // hull of a move tangent to a face), so the two part only where a
  // distance lies that near a threshold; off only so that tests can compare
  // the two.
  bool exact_cylinders{true};
  // Measure a flat end mill's distances in the first-contact search's
  // advancement in closed form (cylinder_triangle_distance), exact up to
  // rounding, where GJK, good to 1e-9 mm, circles the rim some ten
  // iterations a run. A stop then lands where GJK's would only to within
  // that error, so answers differ by roundings, and a search's later
  // passes may take other ways from there; off only so that tests can
  // compare the two.
  bool exact_distances{true};
};

// Unit directions a query also culls along, beside the boxes: the contact
// normals of a search. Any direction is correct; near a convex contact the
// contact normal culls most of what the boxes let through.
struct CullAxes {
  std::array<Eigen::Vector3d, 4> n;
  int count{0};
};

class MeshStencil final : public Stencil {
 public:
  // bodies: closed, outward-wound solids (validated by the loader).
  MeshStencil(const std::vector<TriangleMesh>& bodies, const ToolShape& tool, double plane_z_mm,
              std::string description, MeshStencilOptions options = {});
  MeshStencil(std::vector<Triangle> triangles, const ToolModel& tool, double plane_z_mm, std::string description,
              MeshStencilOptions options = {});

  bool collides(const MachinePoint& p_M) const noexcept override;
  bool sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept override;
  Status nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                      MachinePoint& out_M) const noexcept override;
  std::string describe() const override { return description_; }

  // Exact distance between the tool at p_M and the nearest triangle, capped at
  // max_mm (0 when touching or overlapping a surface). Ignores the plane.
  double clearance_mm(const MachinePoint& p_M, double max_mm) const noexcept;
  // True when the point lies inside one of the solids (winding number).
  bool inside_solid(const Eigen::Vector3d& p) const noexcept;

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
  // this thread's last direction for t (MeshStencilOptions::warm_directions).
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
  std::uint64_t id_;  // tells this stencil's local sets from another's, even at the same address
};

}  // namespace telemill::mesh
