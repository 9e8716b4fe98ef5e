#pragma once
// Time for every loop. Loops never read the system clock directly: they take
// a Clock, so the same code runs in real time or in deterministic lock-step
// simulated time (where a 20-minute link delay is a test of seconds).

#include <atomic>
#include <chrono>
#include <cstdint>

namespace telemill {

using Nanos = std::chrono::nanoseconds;

// A monotonic instant, nanoseconds since an arbitrary epoch of its clock.
// Instants of two hosts are never compared (no clock sync is assumed).
struct MonoTime {
  std::int64_t ns{0};

  friend constexpr auto operator<=>(const MonoTime&, const MonoTime&) = default;
  friend constexpr MonoTime operator+(MonoTime t, Nanos d) { return MonoTime{t.ns + d.count()}; }
  friend constexpr MonoTime operator-(MonoTime t, Nanos d) { return MonoTime{t.ns - d.count()}; }
  friend constexpr Nanos operator-(MonoTime a, MonoTime b) { return Nanos{a.ns - b.ns}; }
  constexpr double seconds() const { return static_cast<double>(ns) * 1e-9; }
};

constexpr Nanos seconds_to_nanos(double s) {
  return Nanos{static_cast<std::int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5))};
}
constexpr double to_seconds(Nanos d) {
  return static_cast<double>(d.count()) * 1e-9;
}

class Clock {
 public:
  virtual ~Clock() = default;
  virtual MonoTime now() const noexcept = 0;
  // Blocks until now() >= t (absolute deadline, so periods do not drift).
  virtual void sleep_until(MonoTime t) noexcept = 0;
};

// CLOCK_MONOTONIC through std::chrono::steady_clock.
class SteadyClock final : public Clock {
 public:
  MonoTime now() const noexcept override;
  void sleep_until(MonoTime t) noexcept override;
};

// Simulated time advanced by its owner (a lock-step scheduler or a test).
// sleep_until does not block: in lock-step the scheduler only runs a task when
// its deadline has come, so a sleep is always already satisfied or a bug.
class SimClock final : public Clock {
 public:
  explicit SimClock(MonoTime start = MonoTime{0}) : now_ns_(start.ns) {}
  MonoTime now() const noexcept override { return MonoTime{now_ns_.load(std::memory_order_acquire)}; }
  void sleep_until(MonoTime t) noexcept override;
  void set(MonoTime t) noexcept { now_ns_.store(t.ns, std::memory_order_release); }
  void advance(Nanos d) noexcept { now_ns_.fetch_add(d.count(), std::memory_order_acq_rel); }

 private:
  std::atomic<std::int64_t> now_ns_;
};

}  // namespace telemill
