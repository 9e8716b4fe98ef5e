# bench_mesh: the analysis step on mesh stencils (10k, 100k, 1M triangles,
# ball and flat end mill) against a plain FCL distance query, and the load +
# precomputation time and memory of a 1M-triangle scene. Prints percentiles.
add_executable(bench_mesh bench_mesh.cpp)
target_link_libraries(bench_mesh PRIVATE telemill::mesh fcl telemill::options)

# bench_mesh_options: one part of the stencil's tuning that changes no
# answer, off against all on, timed in alternating blocks in one process (the
# machine's speed drifts more than most parts change). Prints percentiles and
# ratios.
add_executable(bench_mesh_options bench_mesh_options.cpp)
target_link_libraries(bench_mesh_options PRIVATE telemill_mesh_internals telemill::options)
