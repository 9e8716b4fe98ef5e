#include "telemill/core/clock.hpp"

#include <time.h>

#include <cerrno>

namespace telemill {

MonoTime SteadyClock::now() const noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return MonoTime{static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec};
}

void SteadyClock::sleep_until(MonoTime t) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t.ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t.ns % 1'000'000'000);
  // TIMER_ABSTIME: an absolute deadline does not accumulate wake-up latency.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

void SimClock::sleep_until(MonoTime t) noexcept {
  // Advance rather than block: a lone task on a SimClock (a test) then moves
  // time forward itself. Never moves time backwards.
  std::int64_t cur = now_ns_.load(std::memory_order_acquire);
  while (cur < t.ns && !now_ns_.compare_exchange_weak(cur, t.ns, std::memory_order_acq_rel)) {
  }
}

}  // namespace telemill
