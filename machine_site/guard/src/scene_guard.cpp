#include "telemill/machine_site/scene_guard.hpp"

#include "telemill/machine_site/analytic_part_guard.hpp"
#include "telemill/machine_site/fcl_part_guard.hpp"
#include "telemill/mesh/scene_file.hpp"

namespace telemill::machine_site {

GuardedScene load_guarded_scene(const std::string& scene, const MachineProfile& profile, double tolerance_mm) {
  GuardedScene g;
  if (is_scene_file(scene)) {
    mesh::MeshScene ms = mesh::load_mesh_scene(scene, profile);
    FclGuardOptions opt;
    if (tolerance_mm >= 0.0) opt.tolerance_mm = tolerance_mm;
    g.guard = std::make_unique<FclPartGuard>(ms.bodies, ms.tool, ms.plane_z_mm, "scene '" + ms.name + "'", opt);
    g.stencil = ms.stencil;
  } else {
    const AnalyticSceneInfo info = analytic_scene_info(scene, profile);
    g.guard = tolerance_mm >= 0.0 ? std::make_unique<AnalyticPartGuard>(info, tolerance_mm)
                                  : std::make_unique<AnalyticPartGuard>(info);
    g.stencil = make_analytic_scene(info);
  }
  return g;
}

}  // namespace telemill::machine_site
