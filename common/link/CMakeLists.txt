# telemill_link: the DDS edge of both halves (the only code that sees DDS).
# Wire types come from idl/ (telemill_idl, generated at build time).
add_library(telemill_link
  src/parse.cpp
  src/impairment.cpp
  src/impaired_transport.cpp
  src/convert.cpp
  src/link_options.cpp
  src/link_quality.cpp
  src/dds_support.cpp
  src/peer_monitor.cpp
  src/station_link.cpp
  src/machine_link.cpp
  src/fleet_station.cpp
  src/security.cpp
  src/fleet_observer.cpp
)
add_library(telemill::link ALIAS telemill_link)
target_include_directories(telemill_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telemill_link
  PUBLIC telemill_core telemill_idl fastrtps fastcdr Threads::Threads
  PRIVATE telemill::options spdlog::spdlog)
# Fast DDS's timed locks made visible to ThreadSanitizer (see the file). The
# symbol must be in the executable's dynamic table so that libfastrtps binds
# to it, and -u pulls it out of the archive into every program that links us.
if(TELEMILL_TSAN)
  target_sources(telemill_link PRIVATE src/tsan_clocklock.cpp)
  target_link_options(telemill_link INTERFACE
    "LINKER:--undefined=pthread_mutex_clocklock" "LINKER:--export-dynamic-symbol=pthread_mutex_clocklock")
endif()
# DDS Security: the credential checks read certificates and S/MIME with OpenSSL.
find_package(OpenSSL REQUIRED)
target_link_libraries(telemill_link PRIVATE OpenSSL::Crypto)
# Shipped QoS profiles, found relative to the source tree (no install step).
target_compile_definitions(telemill_link PRIVATE TELEMILL_QOS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../deploy/qos")
