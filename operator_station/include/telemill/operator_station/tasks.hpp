#pragma once
// Scripted operator tasks. A task is a list of machine-space waypoints, each
// reached at a machine-space speed, laid out relative to the scene (sphere,
// plane, wall), then mapped once into a haptic-space hand path through the
// starting haptic<->machine map. The hand spring pulls the grip along it;
// the coupling force and the virtual tool decide where the grip really goes.
//
//  trace-bump  across the sphere bump at the plane height (thesis Fig. 6-1)
//  raster      machinist's zig-zag over the scene, pressing lightly into it
//  hard-push   drive the hand far into the plane (force saturation)
//  rapid       moves at ~10x the machine's speed limit
//  thin-wall   push toward, into and through the thin wall (on a mesh part:
//              against the side of the part)
//  random      seeded random waypoints, speeds and press depths
//  plane-scan  scan along the plane pressing into it (thesis §6.2)

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "telemill/core/mapping.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/operator_station/trajectory.hpp"

namespace telemill {

struct Waypoint {
  MachinePoint p_M{};
  double speed_mm_s{1.0};  // machine-space speed of the move ending here
  double dwell_s{0.0};     // time the hand rests here after arriving
};

struct TaskScript {
  std::string name;
  std::string scene;       // the scene the task is written for
  MachinePoint start_M{};  // where the virtual tool starts (free, inside the envelope)
  std::vector<Waypoint> waypoints;
};

// What a scripted task needs of a scene: the tool, the plane, the part's
// box (the obstacle a pass crosses), a thin wall if there is one, and the
// height at which the tool tip rests on the scene at (x, y). Built from an
// analytic scene or probed from any stencil (a mesh part).
struct TaskScene {
  std::string name;
  ToolShape tool;
  double plane_z_mm{0.0};
  bool has_part{false};
  MachinePoint part_min_M{};
  MachinePoint part_max_M{};
  bool has_wall{false};
  MachinePoint wall_min_M{};
  MachinePoint wall_max_M{};
  std::function<double(double x_mm, double y_mm)> rest_tip_z_mm;
};

TaskScene task_scene(const AnalyticSceneInfo& scene);
// For a stencil known only through its queries: the tip's resting height is
// found by bisection on collides() from above the part box down to the plane
// (the first contact seen from above, to 1 um). The stencil must outlive it.
TaskScene probed_task_scene(std::string name, const ToolShape& tool, double plane_z_mm, const MachinePoint& part_min_M,
                            const MachinePoint& part_max_M, const Stencil& stencil);

std::vector<std::string> task_names();
// The scene a task is written for ("bump-ball" for trace-bump, ...).
std::string default_scene_for_task(const std::string& task);
// Builds the task for the scene; throws std::invalid_argument naming an
// unknown task (and listing the known ones) or a task the scene cannot host.
// `scale` (haptic mm per machine mm) sets how deep the hand presses: press
// depths are chosen in haptic space, where the hand spring acts.
TaskScript make_task(const std::string& name, const TaskScene& scene, const MachineProfile& machine, double scale,
                     std::uint64_t seed);
TaskScript make_task(const std::string& name, const AnalyticSceneInfo& scene, const MachineProfile& machine,
                     double scale, std::uint64_t seed);

// Converts to a hand path: the grip starts at p0_H, which maps to start_M.
HandTrajectory to_hand_path(const TaskScript& task, const HapticMachineMap& map, const HapticPoint& p0_H);
// Haptic start point that centres the task's haptic path in the device's
// workspace (so scripted paths stay clear of the hard stops when they fit).
HapticPoint centred_start_H(const TaskScript& task, double scale, const DeviceProfile& device);
double task_duration_s(const TaskScript& task);

}  // namespace telemill
