#pragma once
// The haptic loop body (thesis §5.4): read the device, compute the coupling
// force against the latest virtual tool, write the force. One call per
// haptic period. No locks, no allocation, no logging: the tool comes from a
// seqlock, the sample goes to the recorder's ring.
//
// A failed device read latches a fault: force zero from then on and the grip
// is published as invalid, so the analysis loop holds the virtual tool. The
// fault clears only on an explicit re-arm.

#include <atomic>
#include <cstdint>

#include "telemill/core/clock.hpp"
#include "telemill/core/coupling.hpp"
#include "telemill/operator_station/device.hpp"
#include "telemill/operator_station/seqlock.hpp"
#include "telemill/operator_station/snapshots.hpp"

namespace telemill {

class Recorder;

struct HapticStats {
  std::uint64_t steps{0};
  std::uint64_t fault_steps{0};  // iterations with force zeroed for a fault
  std::uint64_t saturated_steps{0};
  std::uint64_t tool_read_misses{0};  // seqlock busy: previous tool kept
  double max_force_n{0.0};            // largest force magnitude written
  Status last_fault{Status::ok};
};

class HapticLoop {
 public:
  HapticLoop(const Clock& clock, HapticDevice& device, const CouplingGains& gains, const Seqlock<ToolSnapshot>& tool,
             Seqlock<GripSnapshot>& grip, Recorder* recorder);

  // One iteration at `now`. Returns its own duration by the clock, ns.
  std::int64_t step(MonoTime now, std::int64_t wake_late_ns, std::int64_t period_ns) noexcept;

  // Any thread: asks the loop to clear a latched fault at its next iteration.
  void request_rearm() noexcept { rearm_.store(true, std::memory_order_release); }
  bool faulted() const noexcept { return faulted_.load(std::memory_order_acquire); }
  // Read after the loop stopped (or from its own thread).
  const HapticStats& stats() const noexcept { return stats_; }
  const CouplingGains& gains() const noexcept { return gains_; }
  HapticDevice& device() noexcept { return device_; }

 private:
  const Clock& clock_;
  HapticDevice& device_;
  CouplingGains gains_;
  const Seqlock<ToolSnapshot>& tool_;
  Seqlock<GripSnapshot>& grip_;
  Recorder* recorder_;
  ToolSnapshot last_tool_{};
  std::atomic<bool> faulted_{false};
  std::atomic<bool> rearm_{false};
  std::uint32_t epoch_{0};
  HapticStats stats_{};
};

}  // namespace telemill
