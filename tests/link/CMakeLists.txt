# Link tests. The multi-process tests spawn telemill_link_peer; each test has
# its own DDS domain id (110..129) so ctest can run them in parallel.
add_executable(telemill_link_peer link_peer.cpp attack.cpp)
target_link_libraries(telemill_link_peer PRIVATE telemill::link CLI11::CLI11 telemill::options)
# A stranger on a machine's partition, for the integration tests of stray
# samples and commands (tests/integration/test_intruder.cpp).
add_executable(telemill_link_intruder intruder.cpp)
target_link_libraries(telemill_link_intruder PRIVATE telemill::link CLI11::CLI11 nlohmann_json::nlohmann_json telemill::options)

telemill_add_gtest(test_link_units
  SOURCES test_link_units.cpp test_link_impairment_model.cpp test_link_convert.cpp test_link_discovery.cpp
  LIBS telemill::link CLI11::CLI11
  LABELS link
  TIMEOUT 120)

telemill_add_gtest(test_link_alloc
  SOURCES test_link_alloc.cpp
  LIBS telemill::link telemill_test_alloc_counter
  LABELS link
  TIMEOUT 120)

# The link's threads (publishers, peer monitor, impairment worker) in both
# processes: also the tsan preset's (label concurrency).
telemill_add_gtest(test_link_dds
  SOURCES test_link_dds.cpp test_link_foreign.cpp
  LIBS telemill::link
  LABELS link concurrency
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

# A participant of another DDS vendor (Cyclone DDS, through its C API) on the
# project's own IDL, compiled by Cyclone's idlc into the build tree. The IDL's
# structs carry no extensibility annotation: `-x final` says what fastddsgen
# assumes, so both vendors agree on XCDR1 for them.
find_program(CYCLONEDDS_IDLC idlc REQUIRED)
set(cyclone_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/cyclone_idl)
add_custom_command(
  OUTPUT ${cyclone_gen_dir}/telemill_link.c ${cyclone_gen_dir}/telemill_link.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${cyclone_gen_dir}
  COMMAND ${CYCLONEDDS_IDLC} -x final -o ${cyclone_gen_dir} ${PROJECT_SOURCE_DIR}/idl/telemill_link.idl
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/telemill_link.idl
  COMMENT "idlc telemill_link.idl (Cyclone DDS)"
  VERBATIM)
add_library(telemill_idl_cyclone STATIC ${cyclone_gen_dir}/telemill_link.c)
target_include_directories(telemill_idl_cyclone SYSTEM PUBLIC ${cyclone_gen_dir})
target_link_libraries(telemill_idl_cyclone PUBLIC CycloneDDS::ddsc)
telemill_relax_warnings(telemill_idl_cyclone)
add_executable(telemill_cyclone_peer cyclone_peer.cpp)
target_link_libraries(telemill_cyclone_peer PRIVATE telemill_idl_cyclone telemill::core CLI11::CLI11
  nlohmann_json::nlohmann_json telemill::options)

# The Cyclone peer against a secured and an insecure machine_site (real
# processes, domains 80-81): serial, like the other multi-process runs; not
# slow (about 9 s a test), so the ASan run has it too.
telemill_add_gtest(test_link_cyclone
  SOURCES test_link_cyclone.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS link
  TIMEOUT 240
  SERIAL)
target_compile_definitions(test_link_cyclone PRIVATE
  TELEMILL_LINK_PEER="$<TARGET_FILE:telemill_link_peer>"
  TELEMILL_MACHINE_SITE="$<TARGET_FILE:machine_site>"
  TELEMILL_CYCLONE_PEER="$<TARGET_FILE:telemill_cyclone_peer>"
  TELEMILL_DEPLOY_DIR="${CMAKE_SOURCE_DIR}/deploy")
add_dependencies(test_link_cyclone telemill_link_peer machine_site telemill_cyclone_peer)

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
