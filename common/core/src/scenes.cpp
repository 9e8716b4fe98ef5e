// The analytic scenes, placed relative to a machine profile's envelope so
// that every profile gets the same layout at its own size.

#include "telemill/core/scenes.hpp"

#include <algorithm>
#include <stdexcept>

#include "telemill/core/analytic_stencil.hpp"

namespace telemill {

namespace {

// Layout fractions of the envelope (see docs/core.md, "Scenes").
constexpr double kPlaneHeightFraction = 0.2;   // plane above the envelope floor
constexpr double kSphereRadiusFraction = 0.2;  // of the smallest envelope side
constexpr double kWallMarginFraction = 0.2;    // the wall leaves this much of Y free at each end
constexpr double kWallHeightFraction = 0.5;    // of the height between plane and envelope top
constexpr double kWallThickness_mm = 0.2;
constexpr double kBumpToolRadius_mm = 1.5;  // a 3 mm cutter
// A fine (0.2 mm) ball end mill for the wall: its configuration-space
// obstacle is then 0.4 mm thick, thinner than one step of the hobby-router
// profile, so the scene really tests swept-move checking.
constexpr double kWallToolRadius_mm = 0.1;

}  // namespace

std::vector<std::string> analytic_scene_names() {
  return {"plane", "bump-ball", "bump-flat", "thin-wall"};
}

AnalyticSceneInfo analytic_scene_info(const std::string& name, const MachineProfile& profile) {
  const Eigen::Vector3d lo = profile.envelope_min_M().v;
  const Eigen::Vector3d hi = profile.envelope_max_M().v;
  const Eigen::Vector3d size = hi - lo;
  const Eigen::Vector3d mid = 0.5 * (lo + hi);
  AnalyticSceneInfo s;
  s.name = name;
  s.plane_z_mm = lo.z() + kPlaneHeightFraction * size.z();
  s.tool.kind = ToolKind::ball;
  s.tool.radius_mm = kBumpToolRadius_mm;
  if (name == "plane") return s;
  if (name == "bump-ball" || name == "bump-flat") {
    s.tool.kind = name == "bump-ball" ? ToolKind::ball : ToolKind::flat;
    s.has_sphere = true;
    s.sphere_radius_mm = kSphereRadiusFraction * size.minCoeff();
    // The sphere rests on the plane, so its lower half overhangs it: the tool
    // body, not only the cutter, can meet it below the equator.
    s.sphere_centre_M = MachinePoint(mid.x(), mid.y(), s.plane_z_mm + s.sphere_radius_mm);
    return s;
  }
  if (name == "thin-wall") {
    s.tool.radius_mm = kWallToolRadius_mm;
    s.has_wall = true;
    const double top = s.plane_z_mm + kWallHeightFraction * (hi.z() - s.plane_z_mm);
    s.wall_min_M =
        MachinePoint(mid.x() - 0.5 * kWallThickness_mm, lo.y() + kWallMarginFraction * size.y(), s.plane_z_mm);
    s.wall_max_M = MachinePoint(mid.x() + 0.5 * kWallThickness_mm, hi.y() - kWallMarginFraction * size.y(), top);
    return s;
  }
  std::string known;
  for (const auto& n : analytic_scene_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown analytic scene '" + name + "' (known: " + known + ")");
}

std::shared_ptr<const Stencil> make_analytic_scene(const AnalyticSceneInfo& info) {
  return std::make_shared<const AnalyticStencil>(info);
}

std::shared_ptr<const Stencil> make_analytic_scene(const AnalyticSceneInfo& info, FlatBumpModel flat_model) {
  check_flat_bump_model(flat_model, info);
  return std::make_shared<const AnalyticStencil>(info, flat_model);
}

}  // namespace telemill
