#pragma once
// Deterministic lock-step scheduling on a SimClock: every periodic task runs
// at its deadline, in time order (ties in the order the tasks were added),
// all on the calling thread. A run is then bit-for-bit reproducible and runs
// as fast as the CPU allows. Deadlines are start + round(k * 1e9 / rate), so
// periods that are not a whole number of nanoseconds (30 Hz) do not drift.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "telemill/core/clock.hpp"

namespace telemill {

class LockstepScheduler {
 public:
  using Task = std::function<void(MonoTime deadline)>;

  explicit LockstepScheduler(SimClock& clock) : clock_(clock) {}

  // Adds a task first due at `first` (set-up only; throws on a bad rate).
  void add(std::string name, double rate_hz, MonoTime first, Task task);
  // Runs every deadline <= t_end, then leaves the clock at t_end.
  void run_until(MonoTime t_end);
  MonoTime now() const { return clock_.now(); }
  // Earliest pending deadline (MonoTime max when there are no tasks).
  MonoTime next_deadline() const;

 private:
  struct Entry {
    std::string name;
    double rate_hz;
    MonoTime first;
    std::int64_t k;
    MonoTime due;
    Task task;
  };
  static MonoTime deadline(const Entry& e, std::int64_t k);
  SimClock& clock_;
  std::vector<Entry> tasks_;
};

}  // namespace telemill
