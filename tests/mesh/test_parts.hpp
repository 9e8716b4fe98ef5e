#pragma once
// Parts the mesh tests run on, generated here so the tests need no data files.
#include <cmath>
#include <string>
#include <vector>

#include "telemill/mesh/scene_file.hpp"
#include "telemill/mesh/shapes.hpp"

namespace telemill::mesh::testing {

struct TestPart {
  std::string name;
  std::vector<TriangleMesh> bodies;
  Eigen::Vector3d lo, hi;  // region the random trajectories roam
};

// A wall 0.4 mm thick, thinner than the tool: the test that nothing snaps through.
inline TestPart thin_wall() {
  return {"thin wall", {box_mesh({-10, -0.2, 0}, {10, 0.2, 8})}, {-14, -6, 0}, {14, 6, 14}};
}

// A pocket 4 x 4 mm, 12 mm deep, in a 24 x 24 x 14 block: the shank must not
// touch the walls when the tool reaches the floor.
inline TestPart deep_pocket() {
  std::vector<TriangleMesh> b;
  b.push_back(box_mesh({-12, -12, 0}, {12, 12, 2}));   // floor
  b.push_back(box_mesh({-12, -12, 2}, {-2, 12, 14}));  // walls around the 4 x 4 opening
  b.push_back(box_mesh({2, -12, 2}, {12, 12, 14}));
  b.push_back(box_mesh({-2, -12, 2}, {2, -2, 14}));
  b.push_back(box_mesh({-2, 2, 2}, {2, 12, 14}));
  return {"deep pocket", std::move(b), {-4, -4, 1}, {4, 4, 20}};
}

// A V-groove with a sharp concave bottom (about 37 degrees).
inline TestPart v_corner() {
  std::vector<Eigen::Vector2d> poly{{-10, 0}, {10, 0}, {10, 10}, {2, 10}, {0, 4}, {-2, 10}, {-10, 10}};
  return {"sharp concave corner", {extrude_xz(poly, -8, 8)}, {-6, -6, 3}, {6, 6, 16}};
}

// A wavy relief on a cells x cells grid, floor gridded too: 4 cells^2 + 8 cells triangles.
inline TriangleMesh wavy_block(int cells, double size_mm = 50.0) {
  const double h = size_mm / 2;
  return heightfield_solid(-h, h, -h, h, cells, cells, 0.0, [](double x, double y) {
    return 6.0 + 1.5 * std::sin(0.35 * x) * std::cos(0.27 * y) + 0.8 * std::sin(0.9 * x + 0.4 * y);
  });
}

inline TestPart big_wavy() {
  // 500 x 500 cells: 1,004,000 triangles.
  return {"wavy relief, 1M triangles", {wavy_block(500)}, {-20, -20, 3}, {20, 20, 14}};
}

}  // namespace telemill::mesh::testing
