#pragma once
// A fixed-size histogram of durations for loop timing (wake-up lateness,
// period error, body time). Bins are allocated at construction; add() is
// allocation-free and O(1), so it can run inside the 1 kHz loop. Values past
// the last bin land in an overflow bin; the exact maximum is kept separately.
// Written by one thread; read it after that thread has stopped.

#include <cstdint>
#include <vector>

namespace telemill {

class DurationHistogram {
 public:
  // bin_ns: resolution; bins: number of bins (range = bin_ns * bins).
  DurationHistogram(std::int64_t bin_ns, std::size_t bins);

  void add(std::int64_t ns) noexcept;
  void reset() noexcept;

  std::uint64_t count() const noexcept { return count_; }
  std::int64_t max_ns() const noexcept { return max_ns_; }
  std::int64_t min_ns() const noexcept { return min_ns_; }
  double mean_ns() const noexcept;
  // Upper edge of the bin holding quantile q in [0,1] (so the true quantile is
  // at most one bin below); the exact max for q == 1; 0 when empty.
  std::int64_t quantile_ns(double q) const noexcept;
  std::int64_t bin_ns() const noexcept { return bin_ns_; }

 private:
  std::int64_t bin_ns_;
  std::vector<std::uint64_t> bins_;  // last one is overflow
  std::uint64_t count_{0};
  std::int64_t max_ns_{0};
  std::int64_t min_ns_{0};
  double sum_ns_{0.0};
};

}  // namespace telemill
