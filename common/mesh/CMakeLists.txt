# Triangle-mesh stencils: STL parts, scene files, exact collision remediation.
add_library(telemill_mesh
  src/stl.cpp
  src/triangle_bvh.cpp
  src/mesh_stencil.cpp
  src/swept_queries.cpp
  src/first_contact.cpp
  src/nearest_free.cpp
  src/thread_caches.cpp
  src/scene_file.cpp
  src/shapes.cpp
)
add_library(telemill::mesh ALIAS telemill_mesh)
target_include_directories(telemill_mesh PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(telemill_mesh
  PUBLIC telemill::core Eigen3::Eigen
  PRIVATE telemill::options tomlplusplus::tomlplusplus)

# The module's private headers (the convex code, the stencil's tuning), for
# its own tests only.
add_library(telemill_mesh_internals INTERFACE)
target_include_directories(telemill_mesh_internals INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(telemill_mesh_internals INTERFACE telemill_mesh)

# The part generator: writes config/parts/*.stl (a bracket of real shape).
add_executable(telemill-make-part tools/make_part.cpp)
target_link_libraries(telemill-make-part PRIVATE telemill::mesh telemill::options)
