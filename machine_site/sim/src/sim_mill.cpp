#include "telemill/machine_site/sim_mill.hpp"

#include <cmath>

namespace telemill::machine_site {

SimMillBackend::SimMillBackend(const SimDriveConfig& cfg, MonoTime start)
    : cfg_(cfg),
      axes_{StepperAxisSim(cfg.axis[0]), StepperAxisSim(cfg.axis[1]), StepperAxisSim(cfg.axis[2])},
      epoch_ns_(start.ns),
      t_ns_(start.ns),
      dt_ns_(std::max<std::int64_t>(1, static_cast<std::int64_t>(std::llround(1e9 / cfg.physics_rate_hz)))) {}

void SimMillBackend::advance_to(MonoTime now) noexcept {
  // Fixed physics steps; a remainder shorter than one step waits for the next call.
  // A long gap (a paused process) is simulated in full, so time stays exact.
  while (t_ns_ + dt_ns_ <= now.ns) {
    t_ns_ += dt_ns_;
    const double t_s = seconds(t_ns_);
    const double dt_s = static_cast<double>(dt_ns_) * 1e-9;
    for (StepperAxisSim& a : axes_) a.advance(t_s, dt_s);
    ++physics_steps_;
  }
}

Status SimMillBackend::do_read(MonoTime now, DriveFeedback& out) noexcept {
  advance_to(now);
  for (std::size_t i = 0; i < 3; ++i) {
    const StepperAxisSim& a = axes_[i];
    AxisFeedback& f = out.axis[i];
    f.motor_mm = a.motor_mm();
    f.table_mm = a.table_mm();
    f.generator_mm = a.generator_mm(seconds(now.ns));
    f.generator_rate_mm_s = a.generator_rate_mm_s(seconds(now.ns));
    f.steps_commanded = a.steps_commanded();
    f.steps_taken = a.steps_taken();
    f.steps_lost = a.steps_lost();
  }
  out.table_measured = true;
  return Status::ok;
}

Status SimMillBackend::do_write(MonoTime now, const DriveTargets& targets) noexcept {
  for (double m : targets.motor_mm) {
    if (!std::isfinite(m)) return Status::non_finite_input;
  }
  advance_to(now);
  for (std::size_t i = 0; i < 3; ++i) axes_[i].command(seconds(now.ns), targets.motor_mm[i], seconds(targets.t_ns));
  return Status::ok;
}

Status SimMillBackend::do_enable(bool on, MonoTime now) noexcept {
  advance_to(now);
  for (StepperAxisSim& a : axes_) {
    a.stop_steps();
    a.set_powered(on);
  }
  return Status::ok;
}

Status SimMillBackend::do_home(const std::array<double, 3>& motor_mm, MonoTime now) noexcept {
  for (double m : motor_mm) {
    if (!std::isfinite(m)) return Status::non_finite_input;
  }
  advance_to(now);
  for (std::size_t i = 0; i < 3; ++i) axes_[i].home(motor_mm[i]);
  return Status::ok;
}

Status SimMillBackend::do_stop_output(MonoTime now) noexcept {
  advance_to(now);
  for (StepperAxisSim& a : axes_) a.stop_steps();
  return Status::ok;
}

}  // namespace telemill::machine_site
