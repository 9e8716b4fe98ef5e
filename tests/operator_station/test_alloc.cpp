// The loop bodies never allocate: global operator new is replaced in this
// test binary and counted while the haptic and analysis loops run (device
// read, coupling force, device write, seqlocks, recorder push, analysis
// step, setpoint to the sink and machine status back through the inbox).

#include <gtest/gtest.h>

#include <vector>

#include "alloc_counter.hpp"
#include "run_setup.hpp"

namespace telemill {
namespace {

std::unique_ptr<StationRun> make(const std::string& task, const std::string& machine, const std::string& device) {
  RunSpec spec;
  spec.task = task;
  spec.machine = machine;
  spec.device = device;
  spec.record_dir = std::string(TELEMILL_OS_TEST_TMP) + "/alloc_" + task;
  return make_run(spec);
}

TEST(NoAllocation, CountingWorks) {
  const auto before = telemill::test::thread_allocations();
  std::vector<int> v(100);  // the allocator calls ::operator new (not elidable)
  v[7] = 1;
  EXPECT_EQ(telemill::test::thread_allocations() - before, 1u);
}

// Calls the loop bodies directly, the way the real-time threads do.
TEST(NoAllocation, HapticAndAnalysisLoopBodies) {
  for (const auto& [m, d] :
       {std::pair<std::string, std::string>{"sherline-2001", "suzuki-2001"}, {"hobby-router", "phantom-desktop"}}) {
    auto run = make("random", m, d);
    auto& clock = dynamic_cast<SimClock&>(run->app->clock());
    HapticLoop& h = run->app->haptic_loop();
    AnalysisLoop& a = run->app->analysis_loop();
    std::uint64_t writer_side = 0;
    const auto before = telemill::test::thread_allocations();
    std::int64_t t = clock.now().ns;
    for (int k = 0; k < 20000; ++k) {  // 20 s at 1 kHz, analysis every 10th
      t += 1'000'000;
      clock.set(MonoTime{t});
      h.step(MonoTime{t}, 0, 1'000'000);
      if (k % 10 == 0) a.step(MonoTime{t});
      if (k % 4000 == 0) {
        const auto mid = telemill::test::thread_allocations();
        run->app->recorder()->drain();  // the writer's side may allocate; it is not a loop
        writer_side += telemill::test::thread_allocations() - mid;
      }
    }
    EXPECT_EQ(telemill::test::thread_allocations() - before - writer_side, 0u) << m;
    EXPECT_GT(h.stats().max_force_n, 0.1) << "the loops did no work";
    EXPECT_GT(a.stats().setpoints_sent, 1000u);
  }
}

// The lock-step scheduler driving both loops allocates nothing either.
TEST(NoAllocation, LockstepScheduler) {
  auto run = make("trace-bump", "sherline-2001", "suzuki-2001");
  run->app->step_to(MonoTime{100'000'000});  // warm up (first log lines, file buffers)
  const auto before = telemill::test::thread_allocations();
  run->app->scheduler().run_until(MonoTime{5'000'000'000});
  EXPECT_EQ(telemill::test::thread_allocations() - before, 0u);
}

}  // namespace
}  // namespace telemill
