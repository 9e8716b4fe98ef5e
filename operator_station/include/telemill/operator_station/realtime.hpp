#pragma once
// Real-time plumbing: scheduling class, locked memory, and a periodic thread
// with absolute-deadline sleeps that measures its own timing.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "telemill/core/clock.hpp"
#include "telemill/operator_station/histogram.hpp"

namespace telemill {

// Locks current and future pages (mlockall). Returns an empty string on
// success, otherwise a one-line explanation suitable for a warning.
std::string lock_memory();
// Puts the calling thread into SCHED_FIFO at `priority`. Same return rule.
std::string make_thread_realtime(int priority);

struct LoopTiming {
  DurationHistogram wake_late{1000, 20000};   // 1 µs bins to 20 ms
  DurationHistogram period_err{1000, 20000};  // |actual - nominal| period, 1 µs bins
  DurationHistogram body{50, 20000};          // 50 ns bins to 1 ms
  std::uint64_t overruns{0};                  // woke a whole period or more late
  std::uint64_t iterations{0};
};

// Runs body(deadline, wake_late_ns, period_ns) every period on its own thread.
// The body returns its own duration in ns (it measures the part that is its
// job). Lateness of a whole period or more counts an overrun. Then a loop
// whose output is a feel (the haptic loop) skips to the next future deadline
// rather than bursting; a loop that plans one setpoint per period (the
// analysis loop, catch_up) runs every missed deadline back to back, because
// the machine plays the stream at its planned cadence and a skipped period
// would be a hole in it.
class PeriodicThread {
 public:
  using Body = std::function<std::int64_t(MonoTime deadline, std::int64_t wake_late_ns, std::int64_t period_ns)>;

  // prepare runs once on the new thread before its first period (whatever
  // must not happen inside the loop, e.g. a stencil's per-thread caches).
  PeriodicThread(std::string name, Clock& clock, double rate_hz, int rt_priority, Body body, bool catch_up = false,
                 std::function<void()> prepare = {});
  ~PeriodicThread();
  PeriodicThread(const PeriodicThread&) = delete;
  PeriodicThread& operator=(const PeriodicThread&) = delete;

  void start();
  void stop();  // joins
  // Valid after stop().
  const LoopTiming& timing() const { return timing_; }
  // Empty when SCHED_FIFO was granted; otherwise why not (set once started).
  std::string rt_warning() const;
  bool rt_attempted() const { return rt_done_.load(std::memory_order_acquire); }

 private:
  void run();
  std::string name_;
  Clock& clock_;
  double rate_hz_;
  int rt_priority_;
  Body body_;
  bool catch_up_;
  std::function<void()> prepare_;
  LoopTiming timing_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> rt_done_{false};
  std::string rt_warning_;
  std::thread thread_;
};

}  // namespace telemill
