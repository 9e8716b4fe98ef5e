#pragma once
// Shared pieces of the part-guard tests: the slow smooth stream that
// descends into the bump-ball sphere, and mesh parts with known faces.

#include <cmath>
#include <vector>

#include "support.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/machine_site/setpoint_csv.hpp"
#include "telemill/mesh/scene_file.hpp"

namespace telemill::machine_site::test {

// A feasible stream (within the profile's speed and acceleration) that
// starts at rest over the top of the bump-ball sphere and descends straight
// through it: accelerating at accel_mm_s2 to speed_mm_s, then steady.
// rx_s is on time (lead_s after the start, one period apart).
inline std::vector<TimedSetpoint> descent_into_bump(const MachineProfile& p, double start_above_mm, double speed_mm_s,
                                                    double accel_mm_s2, double duration_s, double lead_s = 0.2) {
  const AnalyticSceneInfo bump = analytic_scene_info("bump-ball", p);
  const double top_z = bump.sphere_centre_M.z() + bump.sphere_radius_mm;  // ball tip touching the top
  const double period_s = p.update_period_s();
  const auto period_ns = static_cast<std::int64_t>(std::llround(period_s * 1e9));
  std::vector<TimedSetpoint> out;
  double z = top_z + start_above_mm, v = 0.0;
  const auto n = static_cast<std::size_t>(duration_s / period_s);
  for (std::size_t k = 0; k < n; ++k) {
    TimedSetpoint t;
    t.rx_s = lead_s + static_cast<double>(k) * period_s;
    t.sp = stream_setpoint(k, period_ns,
                           MachinePoint(bump.sphere_centre_M.x() + 0.3, bump.sphere_centre_M.y() - 0.2, z), 0, 1, 7);
    out.push_back(t);
    v = std::min(speed_mm_s, v + accel_mm_s2 * period_s);
    z -= v * period_s;
  }
  return out;
}

// A 20 x 20 x 4 mm slab, top face at z = 0, sides at x, y = +-10.
inline mesh::TriangleMesh slab() {
  return mesh::box_mesh({-10, -10, -4}, {10, 10, 0});
}

}  // namespace telemill::machine_site::test
