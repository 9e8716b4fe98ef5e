telemill_add_fuzzer(fuzz_machine_core
  SOURCES fuzz_machine_core.cpp
  LIBS telemill::machine_sim telemill::machine_core telemill::core)
