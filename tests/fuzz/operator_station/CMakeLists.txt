# The parser's sources are compiled into the fuzzer itself so that libFuzzer
# instruments them (a prebuilt library would give it no coverage feedback).
set(OS_SRC ${PROJECT_SOURCE_DIR}/operator_station/src)
telemill_add_fuzzer(fuzz_os_replay_parser
  SOURCES fuzz_replay_parser.cpp ${OS_SRC}/replay.cpp ${OS_SRC}/trajectory.cpp ${OS_SRC}/device.cpp
  LIBS telemill::core)
target_include_directories(fuzz_os_replay_parser PRIVATE ${PROJECT_SOURCE_DIR}/operator_station/include)
