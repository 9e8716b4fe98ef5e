#pragma once
// MachineSiteApp: the machine site assembled, without a transport. It owns
// the core and the drive backend and runs the servo loop on a Clock. A
// transport (DDS, an in-process link, a CSV replay) delivers into inbox();
// status and acknowledgements go to the StatusSink given here.
//
//   real time : run_for(duration) / run_until(stop_flag) sleep on the clock
//               to absolute deadlines (no drift) and count overruns;
//   lock-step : step_to(t) runs every servo cycle due up to t at its own
//               deadline time, never reading the clock, so runs repeat bit
//               for bit.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "telemill/core/clock.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/machine_site/config.hpp"
#include "telemill/machine_site/drive.hpp"
#include "telemill/machine_site/drive_config.hpp"
#include "telemill/machine_site/machine_core.hpp"

namespace telemill::machine_site {

// Called on the servo thread just before each cycle (a replay feeding the
// inbox, a test injecting faults). Must be as cycle-safe as the cycle.
class CycleHook {
 public:
  virtual ~CycleHook() = default;
  virtual void before_cycle(MonoTime now) noexcept = 0;
};

struct LoopStats {
  std::uint64_t cycles{0};
  std::uint64_t overruns{0};     // cycles that started a full period late (deadlines skipped)
  std::int64_t max_late_ns{0};   // worst start lateness against the deadline
  std::int64_t max_cycle_ns{0};  // worst cycle duration (clock time)
  std::uint64_t drive_failures{0};
  std::uint64_t stall_catchups{0};  // late cycles after which the core slewed back to the path
};

// "sim" is the only backend so far; throws std::invalid_argument for others.
std::unique_ptr<DriveBackend> make_backend(const std::string& name, const SimDriveConfig& drive, MonoTime start);

class MachineSiteApp {
 public:
  MachineSiteApp(const MachineProfile& profile, const CoreConfig& cfg, std::unique_ptr<DriveBackend> backend,
                 StatusSink& sink, Clock& clock);

  MachineInbox& inbox() noexcept { return *core_; }
  MachineCore& core() noexcept { return *core_; }
  const MachineCore& core() const noexcept { return *core_; }
  DriveBackend& backend() noexcept { return *backend_; }
  Clock& clock() noexcept { return clock_; }
  void set_cycle_hook(CycleHook* hook) noexcept { hook_ = hook; }

  // Lock-step: every cycle with deadline <= t, each at its deadline.
  void step_to(MonoTime t) noexcept;
  // Lock-step host stall: the deadlines before t are missed and skipped, and
  // one cycle runs late at t, as the real-time loop does when the host stalls
  // it; the next cycle is at the first deadline after t. Tests reproduce a
  // stall with it, bit for bit.
  void step_late(MonoTime t) noexcept;
  // Real time on the clock.
  void run_for(Nanos duration) noexcept;
  void run_until(const std::atomic<bool>& stop) noexcept;

  MonoTime next_deadline() const noexcept { return next_; }
  const LoopStats& loop_stats() const noexcept { return stats_; }

 private:
  void cycle(MonoTime now) noexcept;
  // The next deadline after a cycle, skipping those already more than a
  // period past at `after`.
  void next_deadline_after(MonoTime after) noexcept;
  void run_loop(const std::atomic<bool>* stop, MonoTime end) noexcept;

  std::unique_ptr<DriveBackend> backend_;
  std::unique_ptr<MachineCore> core_;
  Clock& clock_;
  CycleHook* hook_{nullptr};
  MonoTime next_;
  LoopStats stats_{};
};

}  // namespace telemill::machine_site
