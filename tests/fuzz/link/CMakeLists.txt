# Arbitrary bytes through the link's decode + validate + convert path.
telemill_add_fuzzer(fuzz_link_decode
  SOURCES fuzz_link_decode.cpp
  LIBS telemill::link)
