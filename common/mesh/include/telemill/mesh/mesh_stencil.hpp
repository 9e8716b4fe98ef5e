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
//
// The queries are const and safe to call from several threads at once. Each
// querying thread keeps caches between queries; its first query allocates
// them, once (about 90 KiB), and they are freed when the thread ends.

#include <memory>
#include <string>
#include <vector>

#include "telemill/core/scenes.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/mesh/triangle_bvh.hpp"

namespace telemill::mesh {

// The tool as a core cylinder grown by a ball, relative to the tip.
struct ToolModel {
  double a_mm{0.0};       // core cylinder radius (0: a segment)
  double z0_mm{0.0};      // core from tip + z0 ...
  double z1_mm{0.0};      // ... to tip + z1
  double margin_mm{0.0};  // ball grown around the core

  static ToolModel from(const ToolShape& tool);  // throws std::invalid_argument on a bad shape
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
};

class StencilImpl;
struct StencilTuning;

class MeshStencil final : public Stencil {
 public:
  // bodies: closed, outward-wound solids (validated by the loader).
  MeshStencil(const std::vector<TriangleMesh>& bodies, const ToolShape& tool, double plane_z_mm,
              std::string description, MeshStencilOptions options = {});
  MeshStencil(std::vector<Triangle> triangles, const ToolModel& tool, double plane_z_mm, std::string description,
              MeshStencilOptions options = {});
  ~MeshStencil() override;
  MeshStencil(const MeshStencil&) = delete;
  MeshStencil& operator=(const MeshStencil&) = delete;

  bool collides(const MachinePoint& p_M) const noexcept override;
  bool sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept override;
  Status nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                      MachinePoint& out_M) const noexcept override;
  std::string describe() const override;
  // Allocates the calling thread's query caches now, not at its first query.
  void prepare_thread() const noexcept override;

  // Exact distance between the tool at p_M and the nearest triangle, capped at
  // max_mm (0 when touching or overlapping a surface). Ignores the plane.
  double clearance_mm(const MachinePoint& p_M, double max_mm) const noexcept;
  // True when the point lies inside one of the solids (winding number).
  bool inside_solid(const Eigen::Vector3d& p) const noexcept;

  const TriangleBvh& bvh() const;
  const ToolModel& tool() const;
  double plane_z_mm() const;
  const MeshStencilOptions& options() const;

 private:
  // Tests build stencils with parts of the tuning switched off, to show
  // what each part changes (common/mesh/src/stencil_tuning.hpp).
  friend std::unique_ptr<MeshStencil> make_tuned_stencil(std::vector<Triangle> triangles, const ToolModel& tool,
                                                         double plane_z_mm, std::string description,
                                                         const StencilTuning& tuning);
  explicit MeshStencil(std::unique_ptr<const StencilImpl> impl);

  std::unique_ptr<const StencilImpl> impl_;
};

}  // namespace telemill::mesh
