#pragma once
// One axis of the simulated stepper mill: step generator, hybrid stepper,
// lead screw with backlash, and a table with inertia and friction.
//
// Step generator: a write makes the commanded path run linearly from where
// it is now to the target at t_end; a step pulse is emitted whenever that
// path crosses the midpoint between two counts (so the count is the path
// rounded to a step), and the field advances one microstep per pulse. If no
// new target comes when the period ends (a late servo cycle), it keeps its
// rate for up to 250 ms, then stops.
//
// Motor: the torque on the rotor is T_pk(w) sin(e) with e the electrical
// angle by which the field leads the rotor; the torque-angle curve repeats
// every 4 full steps (one electrical period). T_pk is the holding torque up
// to the corner speed and falls as corner/speed above it (the drive's
// current can no longer be forced into the windings: roughly constant
// power). Damping acts on the rotor's swing relative to the field. When the
// load needs more than T_pk the rotor falls back by more than half an
// electrical period and settles in the next equilibrium: 4 full steps lost.
//
// Mechanics: the screw turns with the rotor; the nut (and table) is carried
// only when the screw bears on one side of the gap b; inside the gap the
// table coasts against its friction. Coulomb friction is integrated
// implicitly so it stops a body instead of reversing it.
//
// Units inside: rotor position in microsteps, table in mm, time in seconds.

#include <cstdint>

#include "telemill/machine_site/drive_config.hpp"

namespace telemill::machine_site {

// How far the rotor may trail the commanded path while following a stream
// within (a_max, period) without losing steps, in steps: the load angle of
// friction plus full acceleration, asin(T_load / T_h) * (2 / pi) full steps,
// plus the transient after a change of velocity of a_max * period at the
// start of each setpoint segment, about dv / w_n. See docs/proxy-bound.md.
double following_error_steps(const StepperAxisParams& p, double a_max_mm_s2, double period_s);

// What the axis looked like when it first slipped, for a report that can
// tell a field racing ahead (a generator fault) from a rotor falling behind
// (a load it cannot carry).
struct SlipRecord {
  bool seen{false};
  double t_s{0.0};
  double lag_full_steps{0.0};   // field lead just after the slip
  double field_rate_mm_s{0.0};  // the step generator's rate
  double rotor_speed_mm_s{0.0};
  double motor_mm{0.0};  // the commanded count
  double table_mm{0.0};
  double schedule_target_mm{0.0};  // where the current schedule ends, and when
  double schedule_end_s{0.0};
};

class StepperAxisSim {
 public:
  // How long the generator keeps its rate after a period ends without a new
  // target (a late servo cycle). A hardware pulse generator keeps its last
  // rate until the next update comes; so does this one, for up to 250 ms
  // (longer than the worst servo stall seen on the shared build host,
  // 101 ms), then it stops as a watchdog would.
  static constexpr double kCoastS = 0.25;

  explicit StepperAxisSim(const StepperAxisParams& p);

  // Zeroing at a reference: the motor is now at motor_mm (machine space);
  // the nut bears on its + side (reference approached moving in +).
  void home(double motor_mm) noexcept;
  // Schedules the steps to reach motor_mm by t_end (relative to now).
  void command(double now_s, double motor_mm, double t_end_s) noexcept;
  // No further steps (e-stop); the field stays where it is.
  void stop_steps() noexcept;
  void set_powered(bool on) noexcept { powered_ = on; }
  // Advances the physics by dt (one physics step) ending at time t.
  void advance(double t_s, double dt_s) noexcept;

  double motor_mm() const noexcept { return static_cast<double>(count_) / spm_ + origin_mm_; }
  // The generator's commanded path at t (between steps) and its rate.
  double generator_mm(double t_s) const noexcept { return schedule_at(t_s) / spm_ + origin_mm_; }
  double generator_rate_mm_s(double t_s) const noexcept;
  double rotor_mm() const noexcept { return q_ / spm_ + origin_mm_; }
  double table_mm() const noexcept { return x_mm_ + origin_mm_; }
  double rotor_speed_rev_s() const noexcept { return w_ / usteps_per_rev_; }
  std::uint64_t steps_commanded() const noexcept { return steps_commanded_; }
  std::uint64_t steps_lost() const noexcept { return steps_lost_; }
  std::uint64_t steps_taken() const noexcept {
    return steps_commanded_ > steps_lost_ ? steps_commanded_ - steps_lost_ : 0;
  }
  // Field lead over the rotor, in full steps (|.| > 2 means pulled out).
  double lag_full_steps() const noexcept { return (static_cast<double>(count_) - q_) / microsteps_; }
  double steps_per_mm() const noexcept { return spm_; }
  const SlipRecord& first_slip() const noexcept { return first_slip_; }
  // The fastest the step generator was ever scheduled to run, mm/s.
  double max_field_rate_mm_s() const noexcept { return max_field_rate_ / spm_; }

 private:
  void emit_steps(double t_s) noexcept;
  double schedule_at(double t_s) const noexcept;

  StepperAxisParams p_;
  double spm_;
  double microsteps_;
  double usteps_per_rev_;
  double usteps_per_rad_;
  double e_per_ustep_;  // electrical radians per microstep
  double half_gap_mm_;
  double j_rotor_;      // kg m^2
  double j_coupled_;    // rotor plus table reflected through the screw
  double r_m_per_rad_;  // table metres per rotor radian
  double fric_torque_;  // friction of the table seen at the rotor, N m
  double omega_corner_;

  // step generator
  std::int64_t count_{0};
  bool scheduled_{false};
  double sched_s0_{0.0};  // commanded path, microsteps, at sched_t0
  double sched_s1_{0.0};  // and at sched_t1
  double field_rate_sched_{0.0};
  double sched_t0_s_{0.0};
  double sched_t1_s_{0.0};
  double field_rate_{0.0};  // microsteps per second
  bool powered_{false};     // drives start off (DISABLED)

  // physics state
  double q_{0.0};     // rotor, microsteps
  double w_{0.0};     // rotor, microsteps per second
  double x_mm_{0.0};  // table
  double v_mm_s_{0.0};
  double origin_mm_{0.0};  // machine coordinate of count 0 / q 0 / x 0

  std::uint64_t steps_commanded_{0};
  std::uint64_t steps_lost_{0};
  std::int64_t slip_periods_{0};
  SlipRecord first_slip_{};
  double max_field_rate_{0.0};  // microsteps per second
};

}  // namespace telemill::machine_site
