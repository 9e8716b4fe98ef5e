#pragma once
// Scene files: a stencil composed of STL parts with transforms, fixtures
// (boxes or STL solids), the tooling-protection plane and the tool. TOML:
//
//   [scene]   name = "bracket"
//   [tool]    kind = "ball" | "flat" | "bull-nose", radius_mm, corner_radius_mm, length_mm
//   [tooling] plane_z_mm = 0.0        # above the envelope's lowest tip position
//   [[part]]  file = "../parts/x.stl", scale, rotate_deg = [x, y, z], translate_mm = [x, y, z],
//             place = "centred" | "as-is"
//   [[fixture]] kind = "box", min_mm = [..], max_mm = [..]
//   [[fixture]] kind = "stl", file = .., (same transform keys as a part)
//
// Coordinates are relative to the table point: the envelope's centre in X and
// Y, the tooling plane in Z. "centred" (the default) first puts the part's
// box centre on that point and its lowest point on the plane. Relative file
// names are relative to the scene file. Every fault throws SceneError naming
// the file and the key.

#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "telemill/mesh/triangle_mesh.hpp"

namespace telemill::mesh {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Placement {
  double scale{1.0};
  Eigen::Vector3d rotate_deg{Eigen::Vector3d::Zero()};  // about X, then Y, then Z
  Eigen::Vector3d translate_mm{Eigen::Vector3d::Zero()};
  bool centred{true};
};

struct BodySpec {
  std::string label;  // "part 1", "fixture 2", for messages
  bool is_box{false};
  Eigen::Vector3d box_min_mm{Eigen::Vector3d::Zero()};
  Eigen::Vector3d box_max_mm{Eigen::Vector3d::Zero()};
  std::filesystem::path file;  // STL, resolved against the scene file's folder
  Placement placement;
};

struct SceneSpec {
  std::string name;
  ToolShape tool{};
  double plane_z_mm{0.0};
  std::vector<BodySpec> parts;
  std::vector<BodySpec> fixtures;
};

// Parses and checks the keys (not the STL files). Throws SceneError.
SceneSpec parse_scene(std::string_view toml_text, const std::string& source_name,
                      const std::filesystem::path& base_dir);

struct MeshScene {
  std::string name;
  ToolShape tool;
  double plane_z_mm{0.0};            // machine coordinates
  std::vector<TriangleMesh> bodies;  // placed, machine coordinates
  std::vector<std::string> body_labels;
  std::shared_ptr<const MeshStencil> stencil;
};

// Loads the STL files, places the bodies and builds the stencil. Throws
// SceneError (or MeshError for a bad STL).
MeshScene build_scene(const SceneSpec& spec, const MachineProfile& profile, const std::string& source_name,
                      MeshStencilOptions options = {});

// A scene file (.toml) or a bare STL part (centred on the table, lowest point
// on the tooling plane, default tool).
MeshScene load_mesh_scene(const std::filesystem::path& file, const MachineProfile& profile,
                          MeshStencilOptions options = {});

// A box as a closed, outward-wound 12-triangle solid.
TriangleMesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

}  // namespace telemill::mesh

namespace telemill {
// The operator station's --scene: a scene file or a bare STL. Throws
// std::runtime_error (SceneError or MeshError) naming the file and the fault.
std::shared_ptr<const Stencil> load_scene(const std::filesystem::path& file, const MachineProfile& profile);
// True when a --scene argument names a file (it ends in .toml or .stl, in any
// case) rather than an analytic scene.
bool is_scene_file(std::string_view arg);
}  // namespace telemill
