add_library(telemill_core
  src/clock.cpp
  src/mapping.cpp
  src/messages.cpp
  src/profile.cpp
  src/speed_limit.cpp
  src/analytic_stencil.cpp
  src/scenes.cpp
  src/analysis.cpp
  src/coupling.cpp
)
add_library(telemill::core ALIAS telemill_core)
target_include_directories(telemill_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telemill_core PUBLIC Eigen3::Eigen PRIVATE telemill::options tomlplusplus::tomlplusplus)
target_compile_definitions(telemill_core PRIVATE TELEMILL_DEFAULT_CONFIG_DIR="${TELEMILL_CONFIG_DIR}")
