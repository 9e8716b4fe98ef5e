// The servo cycle does not allocate: global operator new is replaced with a
// counting one, and a full stream (with holds, commands, status) runs through
// the core and the simulated mill while the count is watched.

#include <atomic>
#include <cstdlib>
#include <new>

#include "support.hpp"

namespace {
std::atomic<std::uint64_t> g_allocs{0};
}

void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace telemill::machine_site::test {
namespace {

TEST(NoAllocation, CounterWorks) {
  const std::uint64_t before = g_allocs.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocs.load() - before, 2u);
}

TEST(NoAllocation, ServoCycleWithStreamingHoldsAndCommands) {
  const MachineProfile p = sherline();
  Harness h(p);
  const MachinePoint start(20.0, 10.0, 10.0);
  h.enable_and_home(start);
  std::mt19937_64 rng(3);
  const auto sps = feasible_stream(spec_from(p, 3.0), start, rng);
  const auto d = deliver(sps, h.now(), 0.1, rng);
  Command hold;
  hold.machine_id = 1;
  hold.type = CommandType::feed_hold;
  Command estop = hold;
  estop.type = CommandType::estop;

  const std::uint64_t before = g_allocs.load();
  h.play(d, d.back().rx + seconds_to_nanos(1.0));  // streams, then starves into HOLD
  h.inbox().on_command(hold, h.now());
  h.inbox().on_setpoint(sps.front(), h.now());  // a rejection
  h.run_for(0.2);
  h.inbox().on_command(estop, h.now());
  h.run_for(0.2);
  const std::uint64_t during = g_allocs.load() - before;

  EXPECT_EQ(during, 0u);
  EXPECT_EQ(h.counters().executed, sps.size());
  EXPECT_EQ(h.core().state(), MachineState::estop);
}

}  // namespace
}  // namespace telemill::machine_site::test
