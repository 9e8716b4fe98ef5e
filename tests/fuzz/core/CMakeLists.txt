# Fuzzes the profile TOML parser: any input may only end in a profile that
# passes validation or in a ProfileError.
telemill_add_fuzzer(fuzz_core_profile SOURCES fuzz_profile.cpp LIBS telemill::core)
# Seed the corpus with the shipped profiles.
file(GLOB seeds ${PROJECT_SOURCE_DIR}/config/machines/*.toml ${PROJECT_SOURCE_DIR}/config/devices/*.toml)
file(COPY ${seeds} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/fuzz_core_profile_corpus)
