# libFuzzer targets, one folder per component; built in the asan preset only.
# Each runs in ctest for TELEMILL_FUZZ_SECONDS and must end with no crash.
set(TELEMILL_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz target runs under ctest")

# telemill_add_fuzzer(<name> SOURCES <src>... [LIBS <lib>...])
function(telemill_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${F_LIBS} telemill::options)
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
  file(MAKE_DIRECTORY ${corpus})
  add_test(NAME fuzz.${name}
    COMMAND ${name} -max_total_time=${TELEMILL_FUZZ_SECONDS} -seed=1 -rss_limit_mb=2048 ${corpus})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS "fuzz" TIMEOUT 600)
endfunction()

if(TELEMILL_FUZZ)
  foreach(dir core mesh machine_site operator_station link)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endif()
