# Operator-station tests. Closed-loop runs use the lock-step clock, so they
# are deterministic and fast; nothing here depends on real-time timing.
set(OS_LIBS telemill_station_setup telemill::operator_station telemill::core)

telemill_add_gtest(test_os_primitives SOURCES test_primitives.cpp LIBS ${OS_LIBS} LABELS operator_station)
telemill_add_gtest(test_os_replay SOURCES test_replay.cpp LIBS ${OS_LIBS} LABELS operator_station)
telemill_add_gtest(test_os_closed_loop SOURCES test_closed_loop.cpp closed_loop_checks.cpp LIBS ${OS_LIBS}
  LABELS operator_station TIMEOUT 600)
# Every task on the shipped mesh part (scene file and bare STL).
telemill_add_gtest(test_os_mesh_tasks SOURCES test_mesh_tasks.cpp closed_loop_checks.cpp LIBS ${OS_LIBS}
  LABELS operator_station TIMEOUT 600)
target_compile_definitions(test_os_mesh_tasks PRIVATE TELEMILL_CONFIG_DIR="${TELEMILL_CONFIG_DIR}")
telemill_add_gtest(test_os_contact SOURCES test_contact.cpp closed_loop_checks.cpp LIBS ${OS_LIBS}
  LABELS operator_station)
telemill_add_gtest(test_os_determinism SOURCES test_determinism.cpp LIBS ${OS_LIBS} LABELS operator_station)
telemill_add_gtest(test_os_faults SOURCES test_faults.cpp closed_loop_checks.cpp LIBS ${OS_LIBS}
  LABELS operator_station)
telemill_add_gtest(test_os_alloc SOURCES test_alloc.cpp LIBS ${OS_LIBS} telemill_test_alloc_counter LABELS operator_station)
telemill_add_gtest(test_os_plot SOURCES test_plot.cpp LIBS ${OS_LIBS} telemill::plot LABELS operator_station)
target_compile_definitions(test_os_replay PRIVATE TELEMILL_OS_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_compile_definitions(test_os_determinism PRIVATE TELEMILL_OS_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_compile_definitions(test_os_faults PRIVATE TELEMILL_OS_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_compile_definitions(test_os_alloc PRIVATE TELEMILL_OS_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
target_compile_definitions(test_os_plot PRIVATE TELEMILL_OS_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
# telemill-ctl's parsing and printing (no DDS).
telemill_add_gtest(test_ctl_parts SOURCES test_ctl_parts.cpp LIBS telemill_ctl_parts LABELS operator_station)
