# Machine site: the half that runs beside the mill.
#   telemill::machine_core  transport-independent core (validator, playout,
#                           interpolator, hold, backlash compensation, state
#                           machine, drive interface). No DDS, no TOML.
#   telemill::machine_sim   the simulated stepper mill backend and its
#                           drive-file parser.
#   telemill::machine_guard the part guard (FCL on mesh scenes, the exact
#                           functions of analytic ones) and GuardedInbox.
#   telemill::machine_app   MachineSiteApp: core + backend + servo loop.
#   machine_site            the executable.

add_library(telemill_machine_core
  core/src/backlash.cpp
  core/src/catchup.cpp
  core/src/config.cpp
  core/src/drive.cpp
  core/src/machine_commands.cpp
  core/src/machine_core.cpp
  core/src/playout.cpp
  core/src/slew.cpp
  core/src/trajectory.cpp
  core/src/validator.cpp
)
add_library(telemill::machine_core ALIAS telemill_machine_core)
target_include_directories(telemill_machine_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_link_libraries(telemill_machine_core PUBLIC telemill::core PRIVATE telemill::options)

add_library(telemill_machine_sim
  sim/src/drive_config.cpp
  sim/src/sim_mill.cpp
  sim/src/stepper_axis.cpp
)
add_library(telemill::machine_sim ALIAS telemill_machine_sim)
target_include_directories(telemill_machine_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/sim/include)
target_link_libraries(telemill_machine_sim PUBLIC telemill::machine_core
  PRIVATE telemill::options tomlplusplus::tomlplusplus)

add_library(telemill_machine_guard
  guard/src/analytic_part_guard.cpp
  guard/src/fcl_part_guard.cpp
  guard/src/guarded_inbox.cpp
  guard/src/part_guard.cpp
  guard/src/scene_guard.cpp
)
add_library(telemill::machine_guard ALIAS telemill_machine_guard)
target_include_directories(telemill_machine_guard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/guard/include)
target_link_libraries(telemill_machine_guard PUBLIC telemill::machine_core telemill::mesh
  PRIVATE fcl telemill::options)

add_library(telemill_machine_app
  app/src/app.cpp
  app/src/path_monitor.cpp
  app/src/setpoint_csv.cpp
  app/src/summary.cpp
)
add_library(telemill::machine_app ALIAS telemill_machine_app)
target_include_directories(telemill_machine_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/app/include)
target_link_libraries(telemill_machine_app PUBLIC telemill::machine_core telemill::machine_sim
  PRIVATE telemill::options Threads::Threads nlohmann_json::nlohmann_json)

# Under the fuzz build, give libFuzzer coverage of the code it is fuzzing
# (the sanitizer runtime linked into every program of that build provides
# the coverage callbacks).
if(TELEMILL_FUZZ)
  target_compile_options(telemill_machine_core PRIVATE -fsanitize=fuzzer-no-link)
  target_compile_options(telemill_machine_sim PRIVATE -fsanitize=fuzzer-no-link)
endif()

# The executable is the only part of the machine site that sees DDS.
add_executable(machine_site main.cpp dds_edge.cpp)
target_include_directories(machine_site PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(machine_site PRIVATE telemill::machine_app telemill::machine_guard telemill::mesh telemill::link telemill::options
  CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
