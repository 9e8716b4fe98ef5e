# telemill-demo: starts the machine site and the operator station as two
# processes joined by DDS over an impaired link, waits for the run, and
# merges what both report into one summary.
add_executable(telemill-demo
  main.cpp
  process.cpp
  summary.cpp
)
target_include_directories(telemill-demo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telemill-demo PRIVATE telemill::link telemill::operator_station telemill::core CLI11::CLI11 nlohmann_json::nlohmann_json telemill::options)
