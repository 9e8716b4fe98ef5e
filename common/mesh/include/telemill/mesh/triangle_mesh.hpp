#pragma once
// Triangle meshes read from STL files, and the checks that make a mesh a
// usable solid: closed, 2-manifold, consistently wound outward, no degenerate
// or non-finite triangles. Loading happens once at set-up; every fault throws
// MeshError naming the file, the fault and the triangle or edge.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace telemill::mesh {

class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An indexed mesh: vertices welded (identical coordinates share an index).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;                // mm
  std::vector<std::array<std::uint32_t, 3>> triangles;  // counter-clockwise seen from outside

  std::size_t size() const { return triangles.size(); }
  Eigen::Vector3d min_corner() const;
  Eigen::Vector3d max_corner() const;
  double signed_volume_mm3() const;
};

enum class StlFormat : std::uint8_t { binary, ascii };

// Detects the format (a binary file's size is exactly 84 + 50 n; anything
// else that starts with "solid" is ASCII), parses and welds. Throws MeshError
// "<name>: <fault>" on a truncated, malformed or non-finite file. Does not
// validate topology: call validate_solid.
TriangleMesh parse_stl(std::string_view bytes, const std::string& source_name, StlFormat* format = nullptr);
TriangleMesh read_stl(const std::filesystem::path& file, StlFormat* format = nullptr);

// Throws MeshError "<name>: <fault>" unless the mesh is a closed, oriented
// 2-manifold solid with positive volume and no degenerate triangles.
void validate_solid(const TriangleMesh& mesh, const std::string& source_name);

// Reads and validates.
TriangleMesh load_solid_stl(const std::filesystem::path& file);

// Writers, used by the part generator, the tests and the benchmarks.
std::string to_binary_stl(const TriangleMesh& mesh, std::string_view header = "telemill");
std::string to_ascii_stl(const TriangleMesh& mesh, std::string_view name = "telemill");
void write_binary_stl(const TriangleMesh& mesh, const std::filesystem::path& file);

}  // namespace telemill::mesh
