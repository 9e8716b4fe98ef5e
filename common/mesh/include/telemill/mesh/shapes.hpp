#pragma once
// Closed, outward-wound solids made from parameters: the test parts, the
// benchmark parts and the shipped sample part are all built with these.

#include <functional>
#include <vector>

#include "telemill/mesh/triangle_mesh.hpp"

namespace telemill::mesh {

// Sphere as latitude-longitude bands (`bands` >= 3, `segments` >= 3).
TriangleMesh uv_sphere(const Eigen::Vector3d& centre, double radius_mm, int bands, int segments);

// The solid under z = height(x, y) over [x0, x1] x [y0, y1], down to z = base:
// an (nx x ny)-cell grid on top (2 nx ny triangles), walls and a floor.
// height must stay above base.
TriangleMesh heightfield_solid(double x0, double x1, double y0, double y1, int nx, int ny, double base_z,
                               const std::function<double(double, double)>& height);

// A simple polygon in the X-Z plane (counter-clockwise seen from -Y, i.e. x
// right, z up) extruded from y0 to y1.
TriangleMesh extrude_xz(const std::vector<Eigen::Vector2d>& polygon_xz, double y0, double y1);

// Largest distance from the true sphere to the mesh's faces (chordal error).
double sphere_chordal_error(const TriangleMesh& sphere, const Eigen::Vector3d& centre, double radius_mm);

}  // namespace telemill::mesh
