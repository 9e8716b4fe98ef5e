#pragma once
// The drive backend: what turns motor position targets into motion.
//
// One interface for the simulated mill now and real controllers later (a Grbl
// serial jog stream, LinuxCNC's stepgen). The public cycle calls are
// non-virtual: they time each call, check the clock does not run backwards,
// and return a Status; the backend implements the protected do_* hooks, which
// must not throw, block, lock or allocate either.
//
// Cycle contract, once per servo period at machine time `now`:
//   read(now)  -> feedback at now (a simulator advances its physics to now);
//   write(now, targets) -> the motor positions to reach by targets.t_ns
//                          (normally now + one servo period): the step
//                          generator spreads the steps over (now, t_ns].
// After t_ns, until the next write, the generator keeps its rate for a while
// (a late servo cycle must not stop the motor dead), then stops; read()
// reports where it is and how fast it runs, so the core can take up from
// there after a stall (catchup.hpp).
// Positions are in machine space (mm), measured from the home reference.

#include <array>
#include <cstdint>

#include "telemill/core/clock.hpp"
#include "telemill/core/status.hpp"

namespace telemill::machine_site {

struct DriveTargets {
  std::array<double, 3> motor_mm{};  // motor position, backlash compensation included
  std::int64_t t_ns{0};              // when it is to be reached
};

struct AxisFeedback {
  double motor_mm{0.0};  // where the commanded step count puts the motor
  double table_mm{0.0};  // where the table is (a simulator knows; an open-loop drive reports motor_mm)
  // The step generator's commanded path now, between steps (a drive that
  // knows only its count reports motor_mm), and its rate.
  double generator_mm{0.0};
  double generator_rate_mm_s{0.0};
  std::uint64_t steps_commanded{0};  // step pulses emitted
  std::uint64_t steps_taken{0};      // pulses the rotor followed
  std::uint64_t steps_lost{0};       // pulses the rotor did not follow (slips), simulator only
};

struct DriveFeedback {
  std::array<AxisFeedback, 3> axis{};
  bool table_measured{false};  // table_mm is a measurement, not a copy of motor_mm
};

struct DriveCycleStats {
  std::uint64_t reads{0};
  std::uint64_t writes{0};
  std::uint64_t failures{0};  // calls that returned a non-ok status
  std::int64_t last_read_ns{0};
  std::int64_t max_read_ns{0};
  std::int64_t last_write_ns{0};
  std::int64_t max_write_ns{0};
};

class DriveBackend {
 public:
  virtual ~DriveBackend() = default;
  DriveBackend() = default;
  DriveBackend(const DriveBackend&) = delete;
  DriveBackend& operator=(const DriveBackend&) = delete;

  Status read(MonoTime now, DriveFeedback& out) noexcept;
  Status write(MonoTime now, const DriveTargets& targets) noexcept;
  // Drives energised or not (unpowered motors hold nothing).
  Status enable(bool on, MonoTime now) noexcept;
  // Zeroing at a known reference: the motors are now at motor_mm.
  Status home(const std::array<double, 3>& motor_mm, MonoTime now) noexcept;
  // E-stop and faults: no further step pulse, at once, until enable(true).
  Status stop_output(MonoTime now) noexcept;

  const DriveCycleStats& cycle_stats() const noexcept { return stats_; }
  virtual const char* name() const noexcept = 0;

 protected:
  virtual Status do_read(MonoTime now, DriveFeedback& out) noexcept = 0;
  virtual Status do_write(MonoTime now, const DriveTargets& targets) noexcept = 0;
  virtual Status do_enable(bool on, MonoTime now) noexcept = 0;
  virtual Status do_home(const std::array<double, 3>& motor_mm, MonoTime now) noexcept = 0;
  virtual Status do_stop_output(MonoTime now) noexcept = 0;

 private:
  Status checked(MonoTime now) noexcept;
  DriveCycleStats stats_{};
  std::int64_t last_now_ns_{INT64_MIN};
};

}  // namespace telemill::machine_site
