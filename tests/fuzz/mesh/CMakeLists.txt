telemill_add_fuzzer(fuzz_mesh_stl SOURCES fuzz_stl.cpp LIBS telemill::mesh)
telemill_add_fuzzer(fuzz_mesh_scene SOURCES fuzz_scene.cpp LIBS telemill::mesh)
