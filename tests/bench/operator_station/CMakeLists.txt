# bench_haptic_loop: the real-time haptic loop (with the analysis loop and
# the recorder running) for a given duration; prints jitter percentiles.
add_executable(bench_haptic_loop bench_haptic_loop.cpp)
target_link_libraries(bench_haptic_loop PRIVATE telemill_station_setup telemill::options CLI11::CLI11)

# bench_os_loop_body: Google Benchmark of one haptic-loop and one
# analysis-loop iteration on the simulated clock.
add_executable(bench_os_loop_body bench_loop_body.cpp)
target_link_libraries(bench_os_loop_body PRIVATE telemill_station_setup telemill::options benchmark::benchmark)
