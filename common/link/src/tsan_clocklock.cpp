// Built into telemill_link in TELEMILL_TSAN builds only.
//
// libstdc++ 12 implements std::timed_mutex and std::recursive_timed_mutex
// waits on the steady clock with pthread_mutex_clocklock. Fast DDS 2.9.1
// takes most of its internal locks that way (inlined into the library), and
// the ThreadSanitizer runtime of clang 14 has no interceptor for that call:
// it never sees those locks taken but sees them released, reports "unlock of
// an unlocked mutex" on the first DDS write and, had that been suppressed,
// would miss every happens-before edge through those mutexes and report races
// between DDS threads that the locks prevent.
//
// This definition, exported from the executable, takes the place of glibc's
// for the whole process and waits with pthread_mutex_timedlock, which the
// runtime intercepts: the same lock, a deadline on CLOCK_REALTIME instead of
// the requested clock. A wall-clock step during a timed wait can shorten or
// lengthen that one wait; nothing else changes.

#include <pthread.h>
#include <time.h>

#include <cerrno>
#include <cstdint>

namespace {

std::int64_t to_ns(const timespec& t) {
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

timespec from_ns(std::int64_t ns) {
  timespec t{};
  t.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  t.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return t;
}

}  // namespace

extern "C" int pthread_mutex_clocklock(pthread_mutex_t* mutex, clockid_t clock, const timespec* abstime) {
  if (abstime->tv_nsec < 0 || abstime->tv_nsec >= 1'000'000'000) return EINVAL;
  if (clock == CLOCK_REALTIME) return pthread_mutex_timedlock(mutex, abstime);
  if (clock != CLOCK_MONOTONIC) return EINVAL;  // what glibc accepts
  timespec now_clock{}, now_real{};
  clock_gettime(CLOCK_MONOTONIC, &now_clock);
  clock_gettime(CLOCK_REALTIME, &now_real);
  const std::int64_t left_ns = to_ns(*abstime) - to_ns(now_clock);
  const timespec deadline_real = from_ns(to_ns(now_real) + (left_ns > 0 ? left_ns : 0));
  return pthread_mutex_timedlock(mutex, &deadline_real);
}
