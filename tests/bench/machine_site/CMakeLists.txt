# A harness that prints percentiles and CPU shares (not a test).
add_executable(bench_machine_site bench_machine_site.cpp)
target_link_libraries(bench_machine_site PRIVATE telemill::machine_app telemill::machine_sim
  telemill::machine_core telemill::options)

# bench_guard: the part guard's check per setpoint (FCL) beside the
# station's own swept query, on 10k, 100k and 1M triangles. Prints percentiles.
add_executable(bench_guard bench_guard.cpp)
target_link_libraries(bench_guard PRIVATE telemill::machine_guard telemill::mesh telemill::options)
