// Cost of one loop iteration on the simulated clock (no sleeping): the
// haptic loop (device read incl. 10 sub-steps of simulated physics,
// coupling, write, seqlocks, recorder push) and the analysis loop.
#include <benchmark/benchmark.h>

#include "run_setup.hpp"

namespace {

std::unique_ptr<telemill::StationRun> make() {
  telemill::RunSpec spec;
  spec.task = "random";
  return telemill::make_run(spec);
}

void BM_HapticLoopBody(benchmark::State& state) {
  auto run = make();
  auto& clock = dynamic_cast<telemill::SimClock&>(run->app->clock());
  std::int64_t t = 0;
  for (auto _ : state) {
    t += 1'000'000;
    clock.set(telemill::MonoTime{t});
    benchmark::DoNotOptimize(run->app->haptic_loop().step(telemill::MonoTime{t}, 0, 1'000'000));
    if (t % 30'000'000 == 0) run->app->analysis_loop().step(telemill::MonoTime{t});
  }
}
BENCHMARK(BM_HapticLoopBody);

void BM_AnalysisLoopBody(benchmark::State& state) {
  auto run = make();
  auto& clock = dynamic_cast<telemill::SimClock&>(run->app->clock());
  std::int64_t t = 0;
  for (auto _ : state) {
    state.PauseTiming();
    for (int k = 0; k < 33; ++k) {
      t += 1'000'000;
      clock.set(telemill::MonoTime{t});
      run->app->haptic_loop().step(telemill::MonoTime{t}, 0, 1'000'000);
    }
    state.ResumeTiming();
    benchmark::DoNotOptimize(run->app->analysis_loop().step(telemill::MonoTime{t}));
  }
}
BENCHMARK(BM_AnalysisLoopBody);

}  // namespace

BENCHMARK_MAIN();
