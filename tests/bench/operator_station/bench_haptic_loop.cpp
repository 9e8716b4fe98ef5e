// Real-time haptic loop harness: runs the station (simulated operator,
// haptic loop, analysis loop, recorder) on the steady clock for --duration
// seconds and prints the haptic loop's timing percentiles.
//
//   bench_haptic_loop [--duration 60] [--rate 1000] [--load N] [--record DIR]
//
// --load N adds N busy threads at normal priority (the rest of the system
// busy). Figures: wake-up lateness (actual wake - deadline), period error
// |actual period - nominal|, loop-body time, overruns (a whole period late).

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <thread>
#include <vector>

#include "run_setup.hpp"

namespace {

void print(const char* what, const telemill::DurationHistogram& h) {
  auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  std::printf("  %-22s p50 %8.2f us  p99 %8.2f us  p99.9 %8.2f us  max %9.2f us  (n=%llu, bin %.2f us)\n", what,
              us(h.quantile_ns(0.5)), us(h.quantile_ns(0.99)), us(h.quantile_ns(0.999)), us(h.max_ns()),
              static_cast<unsigned long long>(h.count()), us(h.bin_ns()));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace telemill;
  CLI::App cli{"real-time haptic loop timing"};
  RunSpec spec;
  spec.task = "random";
  spec.lockstep = false;
  double duration = 60.0;
  int load = 0;
  bool no_rt = false;
  cli.add_option("--duration", duration, "seconds")->capture_default_str();
  cli.add_option("--rate", spec.haptic_rate_hz, "haptic loop rate, Hz")->capture_default_str();
  cli.add_option("--analysis-rate", spec.analysis_rate_hz, "analysis loop rate, Hz (0: profile)")
      ->capture_default_str();
  cli.add_option("--profile", spec.machine)->capture_default_str();
  cli.add_option("--device", spec.device)->capture_default_str();
  cli.add_option("--task", spec.task)->capture_default_str();
  cli.add_option("--record", spec.record_dir, "also record (the writer thread runs too)");
  cli.add_option("--load", load, "busy threads at normal priority")->capture_default_str();
  cli.add_flag("--no-rt", no_rt, "do not ask for SCHED_FIFO / mlockall");
  CLI11_PARSE(cli, argc, argv);
  spec.realtime_priority = !no_rt;
  spec.duration_s = duration;
  std::unique_ptr<StationRun> run;
  try {
    run = make_run(spec);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_haptic_loop: %s\n", e.what());
    return 2;
  }
  std::atomic<bool> stop{false};
  std::vector<std::thread> hogs;
  for (int i = 0; i < load; ++i) {
    hogs.emplace_back([&stop] {
      volatile double x = 1.0;
      while (!stop.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
    });
  }
  run->run();
  stop = true;
  for (auto& t : hogs) t.join();

  const LoopTiming* h = run->app->haptic_timing();
  const LoopTiming* a = run->app->analysis_timing();
  std::printf(
      "bench_haptic_loop: %.0f s at %.0f Hz, machine %s, device %s, task %s, analysis %.0f Hz, %d load thread(s)%s\n",
      duration, spec.haptic_rate_hz, spec.machine.c_str(), spec.device.c_str(), spec.task.c_str(),
      run->app->config().effective_analysis_rate_hz(), load, spec.record_dir.empty() ? "" : ", recording");
  std::printf("  realtime: %s\n",
              run->app->rt_warning().empty() ? "SCHED_FIFO and mlockall granted" : run->app->rt_warning().c_str());
  std::printf("haptic loop: %llu iterations, %llu overruns\n", static_cast<unsigned long long>(h->iterations),
              static_cast<unsigned long long>(h->overruns));
  print("wake-up lateness", h->wake_late);
  print("period error", h->period_err);
  print("loop body", h->body);
  std::printf("analysis loop: %llu iterations, %llu overruns\n", static_cast<unsigned long long>(a->iterations),
              static_cast<unsigned long long>(a->overruns));
  print("wake-up lateness", a->wake_late);
  print("loop body", a->body);
  if (run->app->recorder() != nullptr) {
    std::printf("recorder: %llu haptic rows, %llu drops\n",
                static_cast<unsigned long long>(run->app->recorder()->haptic_rows()),
                static_cast<unsigned long long>(run->app->recorder()->drops()));
  }
  return 0;
}
