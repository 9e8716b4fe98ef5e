# Mesh stencils: STL reading and validation, scene files, exact distances,
# remediation properties, and the FCL 0.7.0 behaviour the design relies on.
telemill_add_gtest(test_mesh_convex SOURCES test_gjk.cpp test_convex_bounds.cpp test_cylinder.cpp LIBS telemill_mesh_internals telemill_test_support LABELS mesh)
telemill_add_gtest(test_mesh_stencil SOURCES test_stencil.cpp LIBS telemill_mesh_internals telemill_test_support LABELS mesh)
telemill_add_gtest(test_mesh_properties SOURCES test_properties.cpp LIBS telemill::mesh telemill_test_support LABELS mesh slow)
telemill_add_gtest(test_mesh_analysis SOURCES test_analysis.cpp LIBS telemill::mesh telemill_test_support LABELS mesh slow TIMEOUT 600)
telemill_add_gtest(test_mesh_stl SOURCES test_stl.cpp LIBS telemill::mesh LABELS mesh)
telemill_add_gtest(test_mesh_scene SOURCES test_scene.cpp LIBS telemill::mesh LABELS mesh)
target_compile_definitions(test_mesh_scene PRIVATE TELEMILL_CONFIG_DIR="${TELEMILL_CONFIG_DIR}")
telemill_add_gtest(test_mesh_fcl SOURCES test_fcl_defects.cpp LIBS telemill::mesh fcl telemill_test_support LABELS mesh)
telemill_add_gtest(test_mesh_alloc SOURCES test_alloc.cpp LIBS telemill::mesh telemill_test_alloc_counter telemill_test_support LABELS mesh)
