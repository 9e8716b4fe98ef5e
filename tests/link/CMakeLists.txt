# Link tests. The multi-process tests spawn telemill_link_peer; each test has
# its own DDS domain id (110..129) so ctest can run them in parallel.
add_executable(telemill_link_peer link_peer.cpp attack.cpp)
target_link_libraries(telemill_link_peer PRIVATE telemill::link CLI11::CLI11 telemill::options)
# A stranger on a machine's partition, for the integration tests of stray
# samples and commands (tests/integration/test_intruder.cpp).
add_executable(telemill_link_intruder intruder.cpp)
target_link_libraries(telemill_link_intruder PRIVATE telemill::link CLI11::CLI11 nlohmann_json::nlohmann_json telemill::options)

telemill_add_gtest(test_link_units
  SOURCES test_link_units.cpp test_link_discovery.cpp
  LIBS telemill::link CLI11::CLI11
  LABELS link
  TIMEOUT 120)

telemill_add_gtest(test_link_alloc
  SOURCES test_link_alloc.cpp
  LIBS telemill::link telemill_test_alloc_counter
  LABELS link
  TIMEOUT 120)

telemill_add_gtest(test_link_dds
  SOURCES test_link_dds.cpp
  LIBS telemill::link
  LABELS link
  TIMEOUT 120)
target_compile_definitions(test_link_dds PRIVATE TELEMILL_LINK_PEER="$<TARGET_FILE:telemill_link_peer>")
add_dependencies(test_link_dds telemill_link_peer)

# DDS Security: credential checks, attacks on a secured machine_site, the wire.
telemill_add_gtest(test_link_security
  SOURCES test_link_security.cpp
  LIBS telemill::link nlohmann_json::nlohmann_json
  LABELS link
  TIMEOUT 240)
target_compile_definitions(test_link_security PRIVATE
  TELEMILL_LINK_PEER="$<TARGET_FILE:telemill_link_peer>"
  TELEMILL_MACHINE_SITE="$<TARGET_FILE:machine_site>"
  TELEMILL_DEPLOY_DIR="${CMAKE_SOURCE_DIR}/deploy")
add_dependencies(test_link_security telemill_link_peer machine_site)

# bench_fleet's functional facts on 4 sites and 2 stations (domains 74-76).
if(TELEMILL_BENCH)
  telemill_add_gtest(test_link_fleet
    SOURCES test_link_fleet.cpp
    LIBS nlohmann_json::nlohmann_json
    LABELS link
    TIMEOUT 180
    SERIAL)
  target_compile_definitions(test_link_fleet PRIVATE TELEMILL_BENCH_FLEET="$<TARGET_FILE:bench_fleet>")
  add_dependencies(test_link_fleet bench_fleet)
endif()
