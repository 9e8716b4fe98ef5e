set(MS_LIBS telemill::machine_app telemill::machine_sim telemill::machine_core telemill::core)

telemill_add_gtest(test_machine_site
  SOURCES test_validation.cpp test_commands.cpp test_watchdog.cpp test_stepper.cpp test_app.cpp
  LIBS ${MS_LIBS}
  LABELS machine_site)

# Many random streams through the physics: the slow property tests.
telemill_add_gtest(test_machine_site_property
  SOURCES test_property.cpp
  LIBS ${MS_LIBS}
  LABELS machine_site slow
  TIMEOUT 600)

# Replaces global operator new, so it is a program of its own.
telemill_add_gtest(test_machine_site_alloc
  SOURCES test_alloc.cpp
  LIBS ${MS_LIBS}
  LABELS machine_site)
