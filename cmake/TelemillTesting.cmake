include(GoogleTest)

# Every program with a test labelled "concurrency" (and, through their own
# dependencies, the programs those tests start): what the tsan stage of
# deploy/telemill test builds, and nothing else.
add_custom_target(telemill_concurrency_tests)

# telemill_add_gtest(<name> SOURCES <src>... [LIBS <lib>...] [LABELS <label>...] [TIMEOUT <s>] [SERIAL])
# One gtest executable, its tests discovered into ctest with the given labels.
function(telemill_add_gtest name)
  cmake_parse_arguments(T "SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main telemill::options)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set(serial FALSE)
  if(T_SERIAL)
    set(serial TRUE)
  endif()
  # PROPERTIES is itself a flat key/value list that gtest_discover_tests
  # re-splits, so a list of labels cannot pass through it: join them into one
  # label ("mesh_slow"). ctest -L/-LE take regular expressions, so -L mesh and
  # -LE slow both still match it.
  if("concurrency" IN_LIST T_LABELS)
    add_dependencies(telemill_concurrency_tests ${name})
  endif()
  list(JOIN T_LABELS "_" labels)
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${labels}" TIMEOUT ${T_TIMEOUT} RUN_SERIAL ${serial}
    DISCOVERY_TIMEOUT 60)
endfunction()
