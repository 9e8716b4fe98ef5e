# telemill-demo: starts the machine site and the operator station as two
# processes joined by DDS over an impaired link, waits for the run, and
# merges what both report into one summary.
add_executable(telemill-demo
  main.cpp
  process.cpp
  summary.cpp
  demo_pki.cpp
)
target_include_directories(telemill-demo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telemill-demo PRIVATE telemill::link telemill::operator_station telemill::core CLI11::CLI11 nlohmann_json::nlohmann_json telemill::options)
# deploy/pki makes the demo's credentials; found in the source tree (no install step).
target_compile_definitions(telemill-demo PRIVATE TELEMILL_DEPLOY_DIR="${CMAKE_CURRENT_SOURCE_DIR}/..")
