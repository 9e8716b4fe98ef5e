set(MS_LIBS telemill::machine_app telemill::machine_sim telemill::machine_core telemill::core telemill_test_support)

telemill_add_gtest(test_machine_site
  SOURCES test_validation.cpp test_commands.cpp test_watchdog.cpp test_stepper.cpp test_app.cpp
    test_virtual_tool.cpp test_hold.cpp test_stall.cpp test_dither.cpp test_ownership.cpp test_playout_choice.cpp
  LIBS ${MS_LIBS}
  LABELS machine_site)

# The servo, transport and publisher threads in real time (the tsan preset's too).
telemill_add_gtest(test_machine_site_threads
  SOURCES test_threads.cpp
  LIBS ${MS_LIBS}
  LABELS machine_site concurrency)

# Many random streams through the physics: the slow property tests.
telemill_add_gtest(test_machine_site_property
  SOURCES test_property.cpp
  LIBS ${MS_LIBS}
  LABELS machine_site slow
  TIMEOUT 600)

# Replaces global operator new, so it is a program of its own.
telemill_add_gtest(test_machine_site_alloc
  SOURCES test_alloc.cpp
  LIBS ${MS_LIBS} telemill_test_alloc_counter
  LABELS machine_site)

# The binary end to end: replay the shipped CSV square in real time; the
# summary must show every setpoint executed and nothing lost or refused.
add_test(NAME machine_site.replay_csv
  COMMAND ${CMAKE_COMMAND}
    -DBIN=$<TARGET_FILE:machine_site>
    -DCSV=${CMAKE_CURRENT_SOURCE_DIR}/data/sherline_square.csv
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/replay_summary.json
    -P ${CMAKE_CURRENT_SOURCE_DIR}/replay_check.cmake)
set_tests_properties(machine_site.replay_csv PROPERTIES LABELS "machine_site;realtime" TIMEOUT 120)

# Bad input is a clear error and a non-zero exit.
add_test(NAME machine_site.unknown_profile COMMAND machine_site --profile no-such-mill --duration 0.1)
set_tests_properties(machine_site.unknown_profile PROPERTIES LABELS machine_site
  WILL_FAIL TRUE)
add_test(NAME machine_site.bad_latency COMMAND machine_site --playout-latency 3x --duration 0.1)
set_tests_properties(machine_site.bad_latency PROPERTIES LABELS machine_site WILL_FAIL TRUE)

# The part guard: known poses (analytic and FCL, every tool), the inbox that
# runs it, and the lock-step replay of a stream descending into the part.
set(GUARD_LIBS telemill::machine_guard telemill::mesh ${MS_LIBS})
telemill_add_gtest(test_machine_site_guard
  SOURCES test_guard.cpp
  LIBS ${GUARD_LIBS}
  LABELS machine_site)
target_compile_definitions(test_machine_site_guard PRIVATE TELEMILL_CONFIG_DIR="${TELEMILL_CONFIG_DIR}")

# Replaces global operator new: the guard's checks and its inbox, and
# FCL's own fcl::collide (pinned: it allocates).
telemill_add_gtest(test_machine_site_guard_alloc
  SOURCES test_guard_alloc.cpp
  LIBS ${GUARD_LIBS} fcl telemill_test_alloc_counter
  LABELS machine_site)

# The FCL guard against the station's own swept query on random moves near
# a part's surface (fixed seed, every tool).
telemill_add_gtest(test_machine_site_guard_property
  SOURCES test_guard_property.cpp
  LIBS ${GUARD_LIBS}
  LABELS machine_site slow
  TIMEOUT 600)

# The binary as a process, in real time: --setpoints with --scene bump-ball.
telemill_add_gtest(test_machine_site_guard_replay
  SOURCES test_guard_replay.cpp
  LIBS ${GUARD_LIBS} nlohmann_json::nlohmann_json
  LABELS machine_site realtime
  TIMEOUT 120)
target_compile_definitions(test_machine_site_guard_replay PRIVATE TELEMILL_MACHINE_SITE_BIN="$<TARGET_FILE:machine_site>")
add_dependencies(test_machine_site_guard_replay machine_site)
