# One folder per component; each adds its own gtest programs with
# telemill_add_gtest so ctest sees every test with a label.
# The counting allocator of the no-allocation tests (one program each).
add_library(telemill_test_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(telemill_test_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(telemill_test_alloc_counter PRIVATE telemill::options)
# Header-only helpers of the analysis tests (the wandering hand, the stall check).
add_library(telemill_test_support INTERFACE)
target_include_directories(telemill_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)

foreach(dir core mesh machine_site operator_station link integration bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
