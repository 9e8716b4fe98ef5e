// The servo cycle does not allocate: global operator new is replaced with a
// counting one, and a full stream (with holds, commands, status) runs through
// the core and the simulated mill while the count is watched.

#include "alloc_counter.hpp"
#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

TEST(NoAllocation, CounterWorks) {
  const std::uint64_t before = telemill::test::thread_allocations();
  // Through a volatile pointer, so the compiler cannot elide the new-expression.
  std::vector<int>* volatile v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(telemill::test::thread_allocations() - before, 2u);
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

  const std::uint64_t before = telemill::test::thread_allocations();
  h.play(d, d.back().rx + seconds_to_nanos(1.0));  // streams, then starves into HOLD
  h.inbox().on_command(hold, h.now());
  h.inbox().on_setpoint(sps.front(), h.now());  // a rejection
  h.run_for(0.2);
  h.inbox().on_command(estop, h.now());
  h.run_for(0.2);
  const std::uint64_t during = telemill::test::thread_allocations() - before;

  EXPECT_EQ(during, 0u);
  EXPECT_EQ(h.counters().executed, sps.size());
  EXPECT_EQ(h.core().state(), MachineState::estop);
}

}  // namespace
}  // namespace telemill::machine_site::test
