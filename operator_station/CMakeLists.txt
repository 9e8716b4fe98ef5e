# Operator station: haptic device backends, the haptic and analysis loops,
# the recorder, the station app (the seam to the link), and the plotting tool.

add_library(telemill_operator_station
  src/analysis_loop.cpp
  src/app.cpp
  src/config.cpp
  src/device.cpp
  src/haptic_loop.cpp
  src/histogram.cpp
  src/lockstep.cpp
  src/loopback_mill.cpp
  src/realtime.cpp
  src/recorder.cpp
  src/replay.cpp
  src/sdk_device.cpp
  src/sdk_shim_none.cpp
  src/sim_operator.cpp
  src/tasks.cpp
  src/trajectory.cpp
)
add_library(telemill::operator_station ALIAS telemill_operator_station)
target_include_directories(telemill_operator_station PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telemill_operator_station
  PUBLIC telemill::core Threads::Threads
  PRIVATE telemill::options spdlog::spdlog nlohmann_json::nlohmann_json)

# Pictures from a recording: plain SVG, no plotting dependency.
add_library(telemill_plot
  plot/csv_table.cpp
  plot/figures.cpp
  plot/svg.cpp
)
add_library(telemill::plot ALIAS telemill_plot)
target_include_directories(telemill_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/plot/include)
target_link_libraries(telemill_plot PRIVATE telemill::options nlohmann_json::nlohmann_json)

# The executable is the only part of the station that sees DDS.
add_executable(operator_station apps/operator_station_main.cpp apps/station_edge.cpp)
target_include_directories(operator_station PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_link_libraries(operator_station PRIVATE telemill_station_setup telemill::plot telemill::link telemill::options
  spdlog::spdlog CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(telemill-plot apps/telemill_plot_main.cpp)
target_link_libraries(telemill-plot PRIVATE telemill::plot telemill::options)

# The run set-up (profiles, scene, task, device) shared by the binary, the
# tests and the benchmark.
add_library(telemill_station_setup apps/run_setup.cpp)
target_include_directories(telemill_station_setup PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_link_libraries(telemill_station_setup PUBLIC telemill::operator_station
  PRIVATE telemill::mesh telemill::options nlohmann_json::nlohmann_json)

# telemill-ctl: list the machine sites on a domain, send one a command. The
# parts without DDS are a library of their own so the tests can use them.
add_library(telemill_ctl_parts ctl/args.cpp ctl/print.cpp)
target_include_directories(telemill_ctl_parts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ctl)
target_link_libraries(telemill_ctl_parts PUBLIC telemill::link PRIVATE telemill::options nlohmann_json::nlohmann_json)
add_executable(telemill-ctl ctl/main.cpp ctl/inbox.cpp ctl/list.cpp ctl/send.cpp)
target_link_libraries(telemill-ctl PRIVATE telemill_ctl_parts telemill::link telemill::options spdlog::spdlog
  CLI11::CLI11)
