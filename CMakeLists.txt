cmake_minimum_required(VERSION 3.25)
project(telemill VERSION 0.1.0 DESCRIPTION "Direct haptic control of a milling machine across a network" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(TELEMILL_WERROR "Treat compiler warnings as errors" OFF)
option(TELEMILL_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TELEMILL_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(TELEMILL_BENCH "Build the Google Benchmark programs under tests/bench" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(TelemillOptions)
include(TelemillTesting)

# Every dependency is a Debian 12 package; deploy/install-deps installs them.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fcl 0.7 REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
# Another vendor on the domain, for the security tests (tests/link).
find_package(CycloneDDS 0.10 REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(GTest REQUIRED)
if(TELEMILL_BENCH)
  find_package(benchmark REQUIRED)
endif()

enable_testing()

# Where the shipped configuration lives, so binaries and tests find the
# profiles without an install step.
set(TELEMILL_CONFIG_DIR ${CMAKE_CURRENT_SOURCE_DIR}/config)

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(machine_site)
add_subdirectory(operator_station)
add_subdirectory(deploy/launcher)
add_subdirectory(tests)
