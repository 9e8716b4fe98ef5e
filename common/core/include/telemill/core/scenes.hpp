#pragma once
// Tools and the analytic scenes of the thesis (Appendix B, chapter 6), the
// reference every other stencil is tested against. Scene geometry is placed
// relative to the profile's envelope, so every profile gets the same scenes.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "telemill/core/frames.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/stencil.hpp"

namespace telemill {

enum class ToolKind : std::uint8_t { ball, flat, bull_nose };

struct ToolShape {
  ToolKind kind{ToolKind::ball};
  double radius_mm{1.5};         // cutter radius
  double corner_radius_mm{0.0};  // bull-nose only
  double length_mm{20.0};        // cutter plus holder: the length protected above the tip
};

// Where things are in an analytic scene, for scripted tasks, plots and tests.
struct AnalyticSceneInfo {
  std::string name;
  ToolShape tool;
  double plane_z_mm{0.0};  // tooling-protection plane (tool tip may not go below)
  bool has_sphere{false};
  MachinePoint sphere_centre_M{};
  double sphere_radius_mm{0.0};
  bool has_wall{false};
  MachinePoint wall_min_M{};  // thin wall as an axis-aligned box
  MachinePoint wall_max_M{};
};

// Names: "plane", "bump-ball", "bump-flat", "thin-wall". Throws
// std::invalid_argument naming the unknown scene and listing the known ones.
std::vector<std::string> analytic_scene_names();
AnalyticSceneInfo analytic_scene_info(const std::string& name, const MachineProfile& profile);
std::shared_ptr<const Stencil> make_analytic_scene(const AnalyticSceneInfo& info);
// With a choice of flat-end-mill model (analytic_stencil.hpp); checked against the scene.
enum class FlatBumpModel : std::uint8_t;
std::shared_ptr<const Stencil> make_analytic_scene(const AnalyticSceneInfo& info, FlatBumpModel flat_model);

}  // namespace telemill
