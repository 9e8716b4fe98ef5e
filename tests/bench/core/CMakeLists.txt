# bench_core: the analysis step on every analytic scene and profile, and the
# coupling force. Run: build/<preset>/bin/bench_core (see docs/core.md).
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE telemill::core benchmark::benchmark telemill::options)
