# One folder per component; each adds its own gtest programs with
# telemill_add_gtest so ctest sees every test with a label.
foreach(dir core mesh machine_site operator_station link integration bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
