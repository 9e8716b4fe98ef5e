// libFuzzer: the STL reader and validator must reject any byte string with
// MeshError (naming the fault) or accept it, never crash or hang.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "telemill/mesh/triangle_mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const auto m = telemill::mesh::parse_stl(bytes, "fuzz.stl");
    telemill::mesh::validate_solid(m, "fuzz.stl");
  } catch (const telemill::mesh::MeshError&) {
  }
  return 0;
}
