#include "telemill/operator_station/tasks.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace telemill {
namespace {

// Press depths in haptic space: how far behind a surface the hand aims. With
// the hand spring of a few hundred N/m, 10 mm is a light touch (about 3 N of
// hand force) and 80 mm a hard push (about 24 N, beyond every device limit).
constexpr double kLightPressH_mm = 10.0;
constexpr double kHardPushH_mm = 80.0;
constexpr double kSettle_s = 0.5;

struct Geometry {
  double zp;       // plane height (tip may not go below)
  double z_top;    // highest obstacle point for the tip
  double z_above;  // safe travel height
  MachinePoint c;  // scene centre (sphere centre or envelope middle on the plane)
  double half;     // half-length of a pass across the scene, machine mm
  double v;        // a speed the machine can follow on every axis
  double press_M;  // light press depth, machine mm
};

Geometry geometry(const TaskScene& s, const MachineProfile& m, double scale) {
  Geometry g{};
  const MachinePoint lo = m.envelope_min_M();
  const MachinePoint hi = m.envelope_max_M();
  g.zp = s.plane_z_mm;
  g.v = m.max_speed_mm_s().minCoeff() * 0.8;
  g.press_M = kLightPressH_mm / scale;
  if (s.has_part) {
    const double half_x = 0.5 * (s.part_max_M.x() - s.part_min_M.x());
    g.c = MachinePoint(0.5 * (s.part_min_M.x() + s.part_max_M.x()), 0.5 * (s.part_min_M.y() + s.part_max_M.y()), g.zp);
    g.z_top = s.part_max_M.z();
    g.half = half_x + s.tool.radius_mm + 0.3 * half_x;
    // A part wider than the travel: the passes cover what the machine can reach.
    g.half = std::min({g.half, g.c.x() - lo.x() - 1.5, hi.x() - g.c.x() - 1.5});
  } else {
    g.c = MachinePoint(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), g.zp);
    g.z_top = g.zp;
    g.half = std::min(8.0, 0.25 * (hi.x() - lo.x()));
  }
  if (s.has_wall) g.z_top = std::max(g.z_top, s.wall_max_M.z());
  const double clearance = std::max(1.0, 20.0 / scale);
  g.z_above = std::min(g.z_top + clearance, hi.z() - 0.1);
  if (g.z_above <= g.z_top) {
    throw std::invalid_argument("task: scene '" + s.name + "' leaves no travel height below the envelope top");
  }
  return g;
}

Waypoint wp(double x, double y, double z, double speed, double dwell = 0.0) {
  return Waypoint{MachinePoint(x, y, z), speed, dwell};
}

// Height of the tool tip resting on the analytic scene at (x, y): the
// plane, or the top of the sphere as the tip of a ball cutter of radius rt
// sees it. A scripted operator follows this (pressing a little below it), as
// a person tracing the bump does by feel.
double analytic_tip_z(const AnalyticSceneInfo& s, double x, double y) {
  double z = s.plane_z_mm;
  if (s.has_sphere) {
    const double rr = s.sphere_radius_mm + s.tool.radius_mm;
    const double dx = x - s.sphere_centre_M.x(), dy = y - s.sphere_centre_M.y();
    const double q = rr * rr - dx * dx - dy * dy;
    if (q > 0.0) z = std::max(z, s.sphere_centre_M.z() + std::sqrt(q) - s.tool.radius_mm);
  }
  return z;
}

// Waypoints from (xa, y) to (xb, y) following the surface `press` below it.
void follow(std::vector<Waypoint>& out, const TaskScene& s, double xa, double xb, double y, double press,
            double speed) {
  constexpr int kSteps = 48;
  for (int i = 1; i <= kSteps; ++i) {
    const double x = xa + (xb - xa) * i / kSteps;
    out.push_back(Waypoint{MachinePoint(x, y, s.rest_tip_z_mm(x, y) - press), speed, 0.0});
  }
}

// Uniform in [0,1) from the top 53 bits: the same on every standard library.
double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

}  // namespace

TaskScene task_scene(const AnalyticSceneInfo& scene) {
  TaskScene t;
  t.name = scene.name;
  t.tool = scene.tool;
  t.plane_z_mm = scene.plane_z_mm;
  if (scene.has_sphere) {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(scene.sphere_radius_mm);
    t.has_part = true;
    t.part_min_M = MachinePoint(scene.sphere_centre_M.v - r);
    t.part_max_M = MachinePoint(scene.sphere_centre_M.v + r);
  }
  t.has_wall = scene.has_wall;
  t.wall_min_M = scene.wall_min_M;
  t.wall_max_M = scene.wall_max_M;
  t.rest_tip_z_mm = [scene](double x, double y) { return analytic_tip_z(scene, x, y); };
  return t;
}

TaskScene probed_task_scene(std::string name, const ToolShape& tool, double plane_z_mm, const MachinePoint& part_min_M,
                            const MachinePoint& part_max_M, const Stencil& stencil) {
  TaskScene t;
  t.name = std::move(name);
  t.tool = tool;
  t.plane_z_mm = plane_z_mm;
  t.has_part = true;
  t.part_min_M = part_min_M;
  t.part_max_M = part_max_M;
  const double z_free = part_max_M.z() + 1.0;  // above every body of the part
  t.rest_tip_z_mm = [&stencil, plane_z_mm, z_free](double x, double y) {
    double lo = plane_z_mm + 1e-3;
    if (!stencil.collides(MachinePoint(x, y, lo))) return plane_z_mm;
    double hi = z_free;
    if (stencil.collides(MachinePoint(x, y, hi))) return hi;  // something above the part: stay at the top
    while (hi - lo > 1e-3) {
      const double mid = 0.5 * (lo + hi);
      (stencil.collides(MachinePoint(x, y, mid)) ? lo : hi) = mid;
    }
    return hi;
  };
  return t;
}

TaskScript make_task(const std::string& name, const AnalyticSceneInfo& scene, const MachineProfile& machine,
                     double scale, std::uint64_t seed) {
  return make_task(name, task_scene(scene), machine, scale, seed);
}

std::vector<std::string> task_names() {
  return {"trace-bump", "raster", "hard-push", "rapid", "thin-wall", "random", "plane-scan"};
}

std::string default_scene_for_task(const std::string& task) {
  if (task == "thin-wall") return "thin-wall";
  if (task == "hard-push" || task == "rapid" || task == "plane-scan") return "plane";
  return "bump-ball";
}

TaskScript make_task(const std::string& name, const TaskScene& scene, const MachineProfile& machine, double scale,
                     std::uint64_t seed) {
  if (!std::isfinite(scale) || scale <= 0.0) throw std::invalid_argument("task: scale must be finite and > 0");
  const Geometry g = geometry(scene, machine, scale);
  TaskScript t;
  t.name = name;
  t.scene = scene.name;
  const double x0 = g.c.x() - g.half;
  const double x1 = g.c.x() + g.half;
  const double y = g.c.y();
  const double z_press = g.zp - g.press_M;
  if (name == "trace-bump") {
    t.start_M = MachinePoint(x0 - 1.0, y, g.z_above);
    t.waypoints = {wp(x0, y, z_press, g.v, 0.5)};
    follow(t.waypoints, scene, x0, x1, y, g.press_M, g.v);
    t.waypoints.back().dwell_s = 0.5;
    t.waypoints.push_back(wp(x1, y, g.z_above, g.v, 1.0));
  } else if (name == "plane-scan") {
    t.start_M = MachinePoint(x0, y, g.z_above);
    t.waypoints = {wp(x0, y, z_press, g.v, 0.5), wp(x1, y, z_press, g.v, 0.2), wp(x0, y, z_press, g.v, 0.5),
                   wp(x0, y, g.z_above, g.v, 1.0)};
  } else if (name == "raster") {
    const double span_y = scene.has_part ? 0.4 * (scene.part_max_M.y() - scene.part_min_M.y()) : 0.5 * g.half;
    const int rows = 4;
    t.start_M = MachinePoint(x0, y - span_y, g.z_above);
    t.waypoints.push_back(wp(x0, y - span_y, z_press, g.v, 0.3));
    for (int r = 0; r < rows; ++r) {
      const double yr = y - span_y + 2.0 * span_y * r / (rows - 1);
      const bool forward = (r % 2) == 0;
      if (r > 0) t.waypoints.push_back(wp(forward ? x0 : x1, yr, z_press, g.v));
      follow(t.waypoints, scene, forward ? x0 : x1, forward ? x1 : x0, yr, g.press_M, g.v);
      t.waypoints.back().dwell_s = 0.2;
    }
    t.waypoints.push_back(wp(t.waypoints.back().p_M.x(), t.waypoints.back().p_M.y(), g.z_above, g.v, 1.0));
  } else if (name == "hard-push") {
    const double xp = scene.has_part ? x0 - 1.0 : g.c.x();
    t.start_M = MachinePoint(xp, y, g.z_above);
    t.waypoints = {wp(xp, y, g.zp - kHardPushH_mm / scale, g.v, 2.0), wp(xp, y, g.z_above, g.v, 1.0)};
  } else if (name == "rapid") {
    const double fast = 10.0 * machine.max_speed_mm_s().minCoeff();
    const double h = g.half;
    t.start_M = MachinePoint(g.c.x() - h, y - 0.5 * h, g.z_above);
    t.waypoints = {wp(g.c.x() + h, y - 0.5 * h, g.z_above, fast), wp(g.c.x() + h, y + 0.5 * h, g.z_above, fast),
                   wp(g.c.x() - h, y + 0.5 * h, g.z_above, fast), wp(g.c.x() - h, y - 0.5 * h, g.zp, fast),
                   wp(g.c.x() + h, y - 0.5 * h, g.zp - g.press_M, fast, 4.0)};
  } else if (name == "thin-wall") {
    // Against the wall, or on a part without one against the side of the part.
    if (!scene.has_wall && !scene.has_part) {
      throw std::invalid_argument("task thin-wall needs a scene with a wall or a part, not '" + scene.name + "'");
    }
    const Eigen::Vector3d lo = scene.has_wall ? scene.wall_min_M.v : scene.part_min_M.v;
    const Eigen::Vector3d hi = scene.has_wall ? scene.wall_max_M.v : scene.part_max_M.v;
    const Eigen::Vector3d size = hi - lo;
    // The wall's normal is its thin horizontal axis. A part is pushed from
    // -X, 1 mm below its top, clear of the fixtures that hold it lower down.
    const int n = scene.has_wall ? (size.x() <= size.y() ? 0 : 1) : 0;
    const int a = 1 - n;  // along the wall
    const double mid_n = 0.5 * (lo[n] + hi[n]);
    const double off = 0.5 * size[n] + scene.tool.radius_mm + 2.0;
    const double z = scene.has_wall ? g.zp + 0.5 * (std::min(hi.z(), g.z_above) - g.zp) : hi.z() - 1.0;
    auto at = [&](double along, double across, double zz) {
      Eigen::Vector3d p;
      p[a] = along;
      p[n] = across;
      p.z() = zz;
      return MachinePoint(p);
    };
    const double mid_a = 0.5 * (lo[a] + hi[a]);
    t.start_M = at(mid_a, mid_n - off, z);
    const double far = mid_n + off + kLightPressH_mm / scale;
    t.waypoints = {Waypoint{at(mid_a, far, z), g.v, 2.0},
                   Waypoint{at(mid_a, mid_n + off + kHardPushH_mm / scale, z), g.v, 1.5},
                   Waypoint{at(mid_a, mid_n - off, z), g.v, 1.0}};
  } else if (name == "random") {
    std::mt19937_64 rng(seed);
    t.start_M = MachinePoint(x0, y, g.z_above);
    for (int i = 0; i < 8; ++i) {
      const double x = g.c.x() + (2.0 * uniform01(rng) - 1.0) * g.half;
      const double yy = g.c.y() + (2.0 * uniform01(rng) - 1.0) * g.half * 0.5;
      const double z = (g.zp - 2.0 * g.press_M) + uniform01(rng) * (g.z_above - g.zp + 2.0 * g.press_M);
      const double speed = g.v * (0.3 + 2.7 * uniform01(rng));
      const double dwell = 0.5 * uniform01(rng);
      t.waypoints.push_back(wp(x, yy, z, speed, dwell));
    }
    t.waypoints.push_back(wp(t.waypoints.back().p_M.x(), t.waypoints.back().p_M.y(), g.z_above, g.v, 1.0));
  } else {
    std::string known;
    for (const auto& n : task_names()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown task '" + name + "' (known: " + known + ")");
  }
  return t;
}

double task_duration_s(const TaskScript& task) {
  double t = kSettle_s;
  MachinePoint prev = task.start_M;
  for (const auto& w : task.waypoints) {
    t += distance(prev, w.p_M) / w.speed_mm_s + w.dwell_s;
    prev = w.p_M;
  }
  return t;
}

HandTrajectory to_hand_path(const TaskScript& task, const HapticMachineMap& map, const HapticPoint& p0_H) {
  HapticMachineMap m = map;
  m.anchor(p0_H, task.start_M);
  std::vector<TimedPoint> knots;
  knots.push_back({0.0, p0_H});
  double t = kSettle_s;  // let the grip settle before moving
  knots.push_back({t, p0_H});
  MachinePoint prev = task.start_M;
  for (std::size_t i = 0; i < task.waypoints.size(); ++i) {
    const Waypoint& w = task.waypoints[i];
    if (!w.p_M.all_finite() || !std::isfinite(w.speed_mm_s) || w.speed_mm_s <= 0.0 || !std::isfinite(w.dwell_s) ||
        w.dwell_s < 0.0) {
      throw std::invalid_argument("task " + task.name + ": waypoint " + std::to_string(i) +
                                  " has a non-finite point, a speed <= 0 or a negative dwell");
    }
    const double d = distance(prev, w.p_M);
    if (d > 0.0) {
      t += d / w.speed_mm_s;
      knots.push_back({t, m.to_haptic(w.p_M)});
    }
    if (w.dwell_s > 0.0) {
      t += w.dwell_s;
      knots.push_back({t, m.to_haptic(w.p_M)});
    }
    prev = w.p_M;
  }
  return HandTrajectory(std::move(knots));
}

HapticPoint centred_start_H(const TaskScript& task, double scale, const DeviceProfile&) {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  for (const auto& w : task.waypoints) {
    const Eigen::Vector3d d = (w.p_M - task.start_M).v * scale;
    lo = lo.cwiseMin(d);
    hi = hi.cwiseMax(d);
  }
  return HapticPoint(Eigen::Vector3d(-0.5 * (lo + hi)));
}

}  // namespace telemill
