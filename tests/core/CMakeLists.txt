# Core tests. Fast unit tests carry the label "core"; the property tests over
# 100,000+ random trajectories per scene and profile and the brute-force
# sliding comparison carry "slow" instead (skipped in the ASan run, run in
# release).
telemill_add_gtest(test_core_profile SOURCES test_profile.cpp LIBS telemill::core LABELS core)
telemill_add_gtest(test_core_units SOURCES test_mapping.cpp test_coupling.cpp test_speed_limit.cpp
  LIBS telemill::core telemill_test_support LABELS core)
telemill_add_gtest(test_core_stencil SOURCES test_stencil.cpp LIBS telemill::core telemill_test_support LABELS core)
telemill_add_gtest(test_core_sliding SOURCES test_sliding.cpp LIBS telemill::core telemill_test_support LABELS core slow TIMEOUT 600)
telemill_add_gtest(test_core_analysis SOURCES test_analysis.cpp LIBS telemill::core LABELS core)
# Own binary: it replaces the global operator new/delete to count allocations.
telemill_add_gtest(test_core_alloc SOURCES test_alloc.cpp LIBS telemill::core telemill_test_alloc_counter telemill_test_support LABELS core)
telemill_add_gtest(test_core_property SOURCES test_property.cpp LIBS telemill::core telemill_test_support LABELS core slow TIMEOUT 600)
telemill_add_gtest(test_core_liveness SOURCES test_liveness.cpp LIBS telemill::core telemill_test_support LABELS core)
