# A harness that prints percentiles and CPU shares (not a test).
add_executable(bench_machine_site bench_machine_site.cpp)
target_link_libraries(bench_machine_site PRIVATE telemill::machine_app telemill::machine_sim
  telemill::machine_core telemill::options)
