# Google Benchmark programs, one folder per component. Not tests: run them
# with `deploy/telemill bench`; each prints medians and percentiles.
if(TELEMILL_BENCH)
  foreach(dir core mesh machine_site operator_station link fleet)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endif()
