# telemill-demo: starts the machine site and the operator station as two
# processes joined by DDS over an impaired link, waits for the run, and
# merges what both report into one summary.
# The merge and its verdict are a library of their own so that tests can
# feed it summaries and recordings directly.
add_library(telemill_demo_summary STATIC summary.cpp)
target_include_directories(telemill_demo_summary PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telemill_demo_summary PUBLIC nlohmann_json::nlohmann_json PRIVATE telemill::options)

add_executable(telemill-demo
  main.cpp
  process.cpp
  demo_pki.cpp
  preflight.cpp
)
target_include_directories(telemill-demo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telemill-demo PRIVATE telemill_demo_summary telemill::link telemill::operator_station telemill::mesh telemill::core CLI11::CLI11 nlohmann_json::nlohmann_json telemill::options)
# deploy/pki makes the demo's credentials; found in the source tree (no install step).
target_compile_definitions(telemill-demo PRIVATE TELEMILL_DEPLOY_DIR="${CMAKE_CURRENT_SOURCE_DIR}/..")
