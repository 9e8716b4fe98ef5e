#pragma once
// Exact distance between the tool and a triangle (or the hull of a triangle
// swept along a move), by GJK on support functions. Pure math, header only so
// the index traversal inlines it; no allocation.
//
// Every tool of a 3-axis machine is a vertical "core" cylinder grown by a
// ball: ball end mill = vertical segment + ball(r); flat end mill = cylinder
// of radius r, no ball; bull-nose = cylinder of radius r - rc + ball(rc).
// So one support function serves all three, and distances are exact for all
// three: within the GJK tolerance, 1e-9 mm, but for the runs on a
// cylinder's rim that still stall in rounding (docs/mesh.md, Open limits;
// CylinderDistanceConvergesPastCrowdedRimPoints).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace telemill::mesh {

// Vertical cylinder with axis through (x, y), from z0 to z1, radius `a`
// (0 for a segment), grown by `margin` in every direction.
struct ToolCore {
  Eigen::Vector2d axis_xy{0.0, 0.0};
  double z0{0.0}, z1{0.0};
  double a{0.0};
  double margin{0.0};

  // The bottom of the axis: a core's support points move with it.
  Eigen::Vector3d reference() const { return Eigen::Vector3d(axis_xy.x(), axis_xy.y(), z0); }

  Eigen::Vector3d support(const Eigen::Vector3d& d) const {
    Eigen::Vector3d s(axis_xy.x(), axis_xy.y(), d.z() >= 0.0 ? z1 : z0);
    const double h = std::sqrt(d.x() * d.x() + d.y() * d.y());
    if (a > 0.0 && h > 1e-300) {
      s.x() += a * d.x() / h;
      s.y() += a * d.y() / h;
    }
    return s;
  }
};

// Up to 6 points: a triangle, or a triangle and its copy shifted by a move.
struct PointHull {
  std::array<Eigen::Vector3d, 6> p;
  int n{0};
  // p[3..5] are p[0..2] shifted by one vector (a triangle's sweep): every
  // edge of the hull then lies along one of nine of the fifteen pairs (the
  // two triangles' edges and the three shifts), or a run of them in line.
  bool prism{false};

  Eigen::Vector3d support(const Eigen::Vector3d& d) const {
    int best = 0;
    double best_dot = p[0].dot(d);
    for (int i = 1; i < n; ++i) {
      const double v = p[static_cast<std::size_t>(i)].dot(d);
      if (v > best_dot) {
        best_dot = v;
        best = i;
      }
    }
    return p[static_cast<std::size_t>(best)];
  }
};

// A GJK run's final simplex, kept to warm-start the next run on the same
// hull: its core points relative to the core's reference point (so the core
// may move in between) and its hull points.
struct GjkSimplex {
  std::array<Eigen::Vector3d, 4> a_rel, b;
  int n{0};
};

struct GjkResult {
  double distance{0.0};       // between the core and the hull (margin not subtracted)
  Eigen::Vector3d on_core{};  // closest points (meaningful when distance > 0)
  Eigen::Vector3d on_hull{};
  // on_core - on_hull, from the simplex itself (the contact normal's
  // direction); zero where the run ended in overlap.
  Eigen::Vector3d separation{Eigen::Vector3d::Zero()};
  // The gap of the plane normal to `separation` between the two sets: a
  // lower bound on the distance, 0 when unknown.
  double lower{0.0};
};

}  // namespace telemill::mesh
