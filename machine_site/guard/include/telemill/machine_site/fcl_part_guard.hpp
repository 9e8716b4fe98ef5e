#pragma once
// The part guard of a mesh scene, on FCL: the part and its fixtures as one
// fcl::BVHModel<OBBRSS>, the tool's swept volume along a move as FCL shapes,
// and a boolean collision test. Independent of the station's own mesh code
// (common/mesh's box tree and exact swept tests): it shares only the
// triangles, as the scene loader gives them.
//
// The swept volume of a convex tool moving straight from a to b is the
// convex hull of the tool at a and at b. The tool (common/mesh's ToolModel)
// is a vertical core cylinder of radius c from tip + z0 to tip + z1, grown by
// a ball of radius m. The guard builds it from shapes that lie inside it:
//   - ball end mill (c = 0): the sweep of the ball at the tip and of the
//     one at the top of the shank are capsules (exact), and the sweep of the
//     shank between them is the hull of the shank at both ends, each an
//     inscribed prism of N sides; the three together are the whole sweep;
//   - flat end mill (m = 0): the hull of its cylinder at both ends, each an
//     inscribed prism;
//   - bull nose: the hull of the tool at both ends, each as inscribed prisms
//     on rings along its corner arcs.
// The tool is shrunk by the tolerance first (FclGuardOptions). What the
// shapes leave out of the shrunk tool is at most the prism and chord error
// (resolution_mm()).
//
// FCL's own entry point, fcl::collide, allocates on every call (the shape's
// bounding volume is fitted through a std::vector; the default libccd solver
// allocates per triangle tested; the GJK-based solver's penetration step
// allocates on every hit), and the independent solver reports "no
// collision" when that penetration step fails. The guard therefore runs
// FCL's own mesh-shape traversal for OBBRSS models with a bounding box it
// computes itself and a narrow phase that stops at FCL's GJK verdict (no
// depth), after a cull by the triangle's plane; a GJK run that does not
// converge counts as a hit. tests/machine_site/test_guard_alloc.cpp pins
// what fcl::collide does.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "telemill/core/scenes.hpp"
#include "telemill/machine_site/part_guard.hpp"
#include "telemill/mesh/triangle_mesh.hpp"

namespace telemill::machine_site {

struct FclGuardOptions {
  // The tool is shrunk by this on every side, mm. The station keeps its tool
  // within 1e-7 mm of the surface (its exact tests), and FCL's GJK stops
  // within about 1e-3 mm of a decision (it ends a search when two support
  // points come within sqrt(1e-6) mm); 0.02 mm keeps legitimate contact
  // twenty times that away from any doubt and is 12 steps of the Sherline,
  // far finer than such a mill is asked to hold.
  double tolerance_mm{0.02};
  // Sides of the prism inscribed in each circle of the tool. 32 sides leave
  // out 0.48 % of the radius (7 um of a 1.5 mm cutter).
  int prism_sides{32};
  // Rings along a bull-nose corner arc (one quarter circle).
  int corner_rings{6};
  // Drop a triangle before GJK when the tool's shape lies wholly on one side
  // of its plane (the shape's support in closed form). It changes an answer
  // only where the shape is within GJK's own 1e-6 mm of a triangle's plane
  // (GJK calls that a touch, and a hit), far inside the tolerance; off only
  // so that tests can compare.
  bool plane_cull{true};
};

class FclPartGuard final : public PartGuard {
 public:
  // bodies: closed solids in machine coordinates (the scene's part and
  // fixtures); plane_z_mm: the tooling-protection plane. Throws
  // std::invalid_argument naming a bad tool or option, and for no triangles.
  FclPartGuard(const std::vector<mesh::TriangleMesh>& bodies, const ToolShape& tool, double plane_z_mm,
               std::string description, FclGuardOptions options = {});
  ~FclPartGuard() override;
  FclPartGuard(const FclPartGuard&) = delete;
  FclPartGuard& operator=(const FclPartGuard&) = delete;

  GuardVerdict check_move(const MachinePoint& from_M, const MachinePoint& to_M) noexcept override;
  // The tool at p_M meets no surface and its core is inside no solid (a
  // winding count over every triangle: the first point of a stream only).
  GuardVerdict check_point(const MachinePoint& p_M) noexcept override;
  std::string describe() const override;
  double tolerance_mm() const noexcept override;
  double resolution_mm() const noexcept override;

  std::size_t triangle_count() const noexcept;
  // GJK runs that did not converge (each counted as a hit).
  std::uint64_t gjk_failures() const noexcept;
  // Triangles the box tests let through, and those of them that needed GJK
  // (the plane cull settles the rest): what a check costs.
  std::uint64_t leaf_tests() const noexcept;
  std::uint64_t gjk_runs() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace telemill::machine_site
