#pragma once
// The workload both mesh benchmarks time, kept in one place so that
// bench_mesh_options times exactly the steps bench_mesh does: the wavy
// relief, and its fixed contact steps.

#include <Eigen/Core>
#include <cmath>
#include <random>

#include "telemill/core/stencil.hpp"
#include "telemill/core/virtual_tool.hpp"
#include "telemill/mesh/shapes.hpp"

namespace telemill::bench {

// A 50 x 50 mm wavy relief of cells x cells x 4 triangles, its floor at base.
inline mesh::TriangleMesh relief(int cells, const Eigen::Vector3d& base) {
  auto m = mesh::heightfield_solid(-25, 25, -25, 25, cells, cells, 0.0, [](double x, double y) {
    return 6.0 + 1.5 * std::sin(0.35 * x) * std::cos(0.27 * y) + 0.8 * std::sin(0.9 * x + 0.4 * y);
  });
  for (auto& v : m.vertices) v += base;
  return m;
}

struct FixedStep {
  VirtualTool start;
  MachinePoint target;
};

// The next fixed contact step `rng` draws: the tool resting on the surface
// (found by bisection on collides()) at a random point, moving sideways at
// a random speed up to half of max_step_mm a step, the hand 0.5 mm away
// along the move and 0.3 mm into the part.
inline FixedStep draw_fixed_step(const Stencil& s, const Eigen::Vector3d& base, double max_step_mm, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double x = base.x() - 20 + 40 * u(rng), y = base.y() - 20 + 40 * u(rng);
  double lo = base.z(), hi = base.z() + 14.0;
  for (int it = 0; it < 50; ++it) {
    const double z = 0.5 * (lo + hi);
    (s.collides(MachinePoint(x, y, z)) ? lo : hi) = z;
  }
  FixedStep f;
  f.start.p_M = MachinePoint(x, y, hi + 1e-5);
  const double ang = 6.283185307179586 * u(rng);
  const Eigen::Vector3d dir(std::cos(ang), std::sin(ang), 0.0);
  f.start.step_M = MachineVec(Eigen::Vector3d(dir * (0.5 * max_step_mm * u(rng))));
  f.target = MachinePoint(Eigen::Vector3d(f.start.p_M.v + dir * 0.5 + Eigen::Vector3d(0, 0, -0.3)));
  return f;
}

}  // namespace telemill::bench
