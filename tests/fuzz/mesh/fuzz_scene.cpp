// libFuzzer: the scene-file parser must reject any text with SceneError
// (naming the key) or accept it, never crash or hang. STL files are not
// opened here (parse_scene only resolves their names).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "telemill/mesh/scene_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    (void)telemill::mesh::parse_scene(text, "fuzz.toml", "fuzz-dir");
  } catch (const telemill::mesh::SceneError&) {
  }
  return 0;
}
