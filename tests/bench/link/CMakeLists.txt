# Link benchmarks (run with `deploy/telemill bench` or directly).
# bench_link_latency spawns telemill_link_peer from its own directory.
add_executable(bench_link_latency bench_link_latency.cpp)
target_link_libraries(bench_link_latency PRIVATE telemill::link telemill::options)
add_dependencies(bench_link_latency telemill_link_peer)

add_executable(bench_link_codec bench_link_codec.cpp)
target_link_libraries(bench_link_codec PRIVATE telemill::link benchmark::benchmark telemill::options)
# The secured cases make their credentials with deploy/pki (source tree).
target_compile_definitions(bench_link_latency PRIVATE TELEMILL_DEPLOY_DIR="${CMAKE_SOURCE_DIR}/deploy")
