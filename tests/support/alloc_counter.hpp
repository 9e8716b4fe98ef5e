#pragma once
// Counting allocator for the no-allocation tests. Linking the
// telemill_test_alloc_counter object library into a test program replaces
// every global operator new and delete with ones that count, per thread, and
// then use malloc and free; a test compares the count of the thread that runs
// the code under test before and after. Other threads of the program (DDS,
// the recorder's writer, the logger) do not disturb it.

#include <cstdint>

namespace telemill::test {

// Allocations made by the calling thread so far, every variant of operator
// new (plain, array, nothrow, aligned) included.
std::uint64_t thread_allocations() noexcept;

}  // namespace telemill::test
