# Both halves together. Lock-step: in one process on simulated time through
# SimLink. Two-process: the demo launcher with real DDS between real
# processes, over the impaired link.
add_library(telemill_lockstep_system STATIC lockstep_system.cpp)
target_include_directories(telemill_lockstep_system PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telemill_lockstep_system PUBLIC telemill_station_setup telemill::machine_app telemill::options)

telemill_add_gtest(test_integration_lockstep
  SOURCES test_lockstep_delay.cpp test_lockstep_recovery.cpp
  LIBS telemill_lockstep_system
  LABELS integration
  TIMEOUT 600)

# Two-process runs: serial, so the real-time loops of one run do not compete
# with another's on this 2-core machine (their timing is measured).
telemill_add_gtest(test_integration_two_process
  SOURCES test_two_process.cpp
  LIBS nlohmann_json::nlohmann_json telemill::machine_sim
  LABELS "integration;slow"
  TIMEOUT 900
  SERIAL)
target_compile_definitions(test_integration_two_process PRIVATE TELEMILL_CONFIG_DIR="${TELEMILL_CONFIG_DIR}")
telemill_add_gtest(test_integration_faults
  SOURCES test_faults.cpp
  LIBS nlohmann_json::nlohmann_json telemill::machine_sim
  LABELS "integration;slow"
  TIMEOUT 900
  SERIAL)
telemill_add_gtest(test_integration_hard_links
  SOURCES test_hard_links.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS "integration;slow"
  TIMEOUT 600
  SERIAL)

# The demo's verdict on summaries and recordings written by the test.
telemill_add_gtest(test_demo_summary
  SOURCES test_demo_summary.cpp
  LIBS telemill_demo_summary
  LABELS integration
  TIMEOUT 60)

# A stranger's samples and commands while the demo runs (real DDS, three
# processes): serial, like the other two-process runs.
telemill_add_gtest(test_integration_intruder
  SOURCES test_intruder.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS "integration;slow"
  TIMEOUT 600
  SERIAL)
telemill_add_gtest(test_integration_handover
  SOURCES test_handover.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS "integration;slow"
  TIMEOUT 300
  SERIAL)
add_dependencies(test_integration_intruder telemill_link_intruder)
# Two hosts made of network namespaces (deploy/netns, needs root; skipped
# otherwise): one LAN, and two subnets across a router. Serial for the same
# reason as the two-process runs; each run is about 10 s.
telemill_add_gtest(test_integration_two_hosts
  SOURCES test_two_hosts.cpp
  LIBS nlohmann_json::nlohmann_json telemill::machine_sim
  LABELS integration
  TIMEOUT 180
  SERIAL)
target_compile_definitions(test_integration_two_hosts PRIVATE TELEMILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_integration_two_hosts telemill-demo machine_site operator_station)
# Another DDS vendor's participant (Cyclone DDS, tests/link/cyclone_peer.cpp)
# while a secured and an insecure demo run: serial, like the other
# multi-process runs.
telemill_add_gtest(test_integration_cyclone
  SOURCES test_cyclone.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS "integration;slow"
  TIMEOUT 300
  SERIAL)
add_dependencies(test_integration_cyclone telemill_cyclone_peer telemill-demo machine_site operator_station)

# telemill-ctl against real machine sites (and one operator station) over
# secured DDS, credentials made by deploy/pki: serial like the other
# multi-process runs.
telemill_add_gtest(test_integration_ctl
  SOURCES test_ctl.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS "integration;slow"
  TIMEOUT 300
  SERIAL)
target_compile_definitions(test_integration_ctl PRIVATE TELEMILL_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
add_dependencies(test_integration_ctl telemill-ctl machine_site operator_station)
