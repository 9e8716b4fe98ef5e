#pragma once
// The simulated stepper mill as a drive backend: three StepperAxisSim, their
// physics advanced in fixed steps of 1/physics_rate_hz up to each read().
// It reports the table position as a measurement (only a simulator can).

#include <array>

#include "telemill/machine_site/drive.hpp"
#include "telemill/machine_site/drive_config.hpp"
#include "telemill/machine_site/stepper_axis.hpp"

namespace telemill::machine_site {

class SimMillBackend final : public DriveBackend {
 public:
  // cfg must have passed validate_drive_config (load/parse do that).
  explicit SimMillBackend(const SimDriveConfig& cfg, MonoTime start = MonoTime{0});

  const char* name() const noexcept override { return "sim"; }
  const StepperAxisSim& axis(int i) const noexcept { return axes_[static_cast<std::size_t>(i)]; }
  const SimDriveConfig& config() const noexcept { return cfg_; }
  std::uint64_t physics_steps() const noexcept { return physics_steps_; }

 protected:
  Status do_read(MonoTime now, DriveFeedback& out) noexcept override;
  Status do_write(MonoTime now, const DriveTargets& targets) noexcept override;
  Status do_enable(bool on, MonoTime now) noexcept override;
  Status do_home(const std::array<double, 3>& motor_mm, MonoTime now) noexcept override;
  Status do_stop_output(MonoTime now) noexcept override;

 private:
  void advance_to(MonoTime now) noexcept;
  double seconds(std::int64_t ns) const noexcept { return static_cast<double>(ns - epoch_ns_) * 1e-9; }

  SimDriveConfig cfg_;
  std::array<StepperAxisSim, 3> axes_;
  std::int64_t epoch_ns_;
  std::int64_t t_ns_;   // physics time
  std::int64_t dt_ns_;  // physics step
  std::uint64_t physics_steps_{0};
};

}  // namespace telemill::machine_site
