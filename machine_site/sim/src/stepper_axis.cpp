#include "telemill/machine_site/stepper_axis.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace telemill::machine_site {
namespace {

// One implicit Coulomb-friction step: friction removes up to `f` of speed and
// never reverses the motion (so a body at rest under a small force sticks).
double coulomb(double v, double f) noexcept {
  if (std::fabs(v) <= f) return 0.0;
  return v - std::copysign(f, v);
}

}  // namespace

double following_error_steps(const StepperAxisParams& p, double a_max_mm_s2, double period_s) {
  const double r = p.lead_mm * 1e-3 / (2.0 * std::numbers::pi);
  const double j_c = p.rotor_inertia_kg_m2 + p.moving_mass_kg * r * r;
  const double alpha = a_max_mm_s2 * 1e-3 / r;  // rad/s^2
  const double t_load = p.friction_n * r / p.screw_efficiency + j_c * alpha;
  const double load_full_steps = std::asin(std::min(1.0, t_load / p.holding_torque_nm)) * 2.0 / std::numbers::pi;
  const double n_r = p.full_steps_per_rev / 4.0;
  const double omega_n = std::sqrt(p.holding_torque_nm * n_r / j_c);
  const double dv_steps_s = a_max_mm_s2 * period_s * p.steps_per_mm();
  return load_full_steps * p.microsteps + dv_steps_s / omega_n;
}

StepperAxisSim::StepperAxisSim(const StepperAxisParams& p) : p_(p) {
  spm_ = p.steps_per_mm();
  microsteps_ = static_cast<double>(p.microsteps);
  usteps_per_rev_ = static_cast<double>(p.full_steps_per_rev * p.microsteps);
  usteps_per_rad_ = usteps_per_rev_ / (2.0 * std::numbers::pi);
  e_per_ustep_ = (std::numbers::pi / 2.0) / microsteps_;  // a full step is a quarter electrical period
  half_gap_mm_ = 0.5 * p.backlash_mm;
  j_rotor_ = p.rotor_inertia_kg_m2;
  r_m_per_rad_ = p.lead_mm * 1e-3 / (2.0 * std::numbers::pi);
  j_coupled_ = j_rotor_ + p.moving_mass_kg * r_m_per_rad_ * r_m_per_rad_;
  fric_torque_ = p.friction_n * r_m_per_rad_ / p.screw_efficiency;
  omega_corner_ = 2.0 * std::numbers::pi * p.corner_speed_rev_s;
  home(0.0);
}

void StepperAxisSim::home(double motor_mm) noexcept {
  // Keep the physical state; move the coordinate origin so the commanded
  // count reads motor_mm, and put the nut against the + side of the gap.
  origin_mm_ = motor_mm - static_cast<double>(count_) / spm_;
  x_mm_ = q_ / spm_ - half_gap_mm_;
  v_mm_s_ = w_ / spm_;
  scheduled_ = false;
  field_rate_ = 0.0;
}

void StepperAxisSim::command(double now_s, double motor_mm, double t_end_s) noexcept {
  const double target = (motor_mm - origin_mm_) * spm_;  // microsteps, not rounded
  // Far beyond any travel: a corrupt target must not overflow the counter.
  if (!std::isfinite(target) || std::fabs(target) > 9.0e15) return;
  // Continue from where the old schedule is now, so the commanded path is
  // continuous; the count is that path rounded to the nearest step.
  sched_s0_ = schedule_at(now_s);
  sched_s1_ = target;
  sched_t0_s_ = now_s;
  sched_t1_s_ = std::max(t_end_s, now_s + 1e-9);
  field_rate_sched_ = (sched_s1_ - sched_s0_) / (sched_t1_s_ - sched_t0_s_);
  field_rate_ = field_rate_sched_;
  max_field_rate_ = std::max(max_field_rate_, std::fabs(field_rate_sched_));
  scheduled_ = true;
}

double StepperAxisSim::schedule_at(double t_s) const noexcept {
  if (!scheduled_) return static_cast<double>(count_);
  // Past the end of the period the generator keeps its last rate for a
  // while (as a pulse generator running between servo updates does), so a
  // late servo cycle does not stop the motor dead and then burst.
  const double t = std::clamp(t_s, sched_t0_s_, sched_t1_s_ + kCoastS);
  return sched_s0_ + field_rate_sched_ * (t - sched_t0_s_);
}

double StepperAxisSim::generator_rate_mm_s(double t_s) const noexcept {
  if (!scheduled_ || t_s >= sched_t1_s_ + kCoastS) return 0.0;
  return field_rate_sched_ / spm_;
}

void StepperAxisSim::stop_steps() noexcept {
  scheduled_ = false;
  field_rate_ = 0.0;
}

void StepperAxisSim::emit_steps(double t_s) noexcept {
  if (!scheduled_) return;
  if (t_s >= sched_t1_s_ + kCoastS) field_rate_ = 0.0;
  // A step falls when the commanded path crosses the midpoint between two
  // counts: the count never differs from the path by more than half a step.
  const double want_d = std::round(schedule_at(t_s));
  const auto want = static_cast<std::int64_t>(want_d);
  const std::int64_t pulses = want - count_;
  steps_commanded_ += static_cast<std::uint64_t>(pulses < 0 ? -pulses : pulses);
  count_ = want;
}

void StepperAxisSim::advance(double t_s, double dt_s) noexcept {
  emit_steps(t_s);

  // Motor torque.
  const double omega = w_ / usteps_per_rad_;  // rad/s
  const double speed = std::fabs(omega);
  const double t_pk = speed <= omega_corner_ ? p_.holding_torque_nm : p_.holding_torque_nm * omega_corner_ / speed;
  double t_em = 0.0;
  if (powered_) {
    const double lead_e = (static_cast<double>(count_) - q_) * e_per_ustep_;
    const double omega_field = field_rate_ / usteps_per_rad_;
    t_em = t_pk * std::sin(lead_e) + p_.slip_damping_nm_s_per_rad * (omega_field - omega);
    t_em = std::clamp(t_em, -t_pk, t_pk);
  }
  const double t_drive = t_em - p_.viscous_damping_nm_s_per_rad * omega;

  // Candidate motions: rotor and table together, or each on its own.
  const double v_table_free = coulomb(v_mm_s_, p_.friction_n / p_.moving_mass_kg * 1e3 * dt_s);
  const double omega_coupled = coulomb(omega + t_drive / j_coupled_ * dt_s, fric_torque_ / j_coupled_ * dt_s);
  const double v_coupled = omega_coupled * r_m_per_rad_ * 1e3;  // mm/s
  const double gap = q_ / spm_ - x_mm_;                         // motor minus table, mm
  const double tol = 1e-9;
  bool coupled = half_gap_mm_ <= 0.0;
  if (!coupled && gap >= half_gap_mm_ - tol && v_coupled >= v_table_free) coupled = true;   // screw pushes +
  if (!coupled && gap <= -half_gap_mm_ + tol && v_coupled <= v_table_free) coupled = true;  // screw pushes -

  if (coupled) {
    w_ = omega_coupled * usteps_per_rad_;
    q_ += w_ * dt_s;
    v_mm_s_ = v_coupled;
    x_mm_ = q_ / spm_ - std::clamp(gap, -half_gap_mm_, half_gap_mm_);
  } else {
    w_ = (omega + t_drive / j_rotor_ * dt_s) * usteps_per_rad_;
    q_ += w_ * dt_s;
    v_mm_s_ = v_table_free;
    x_mm_ += v_mm_s_ * dt_s;
    const double g = q_ / spm_ - x_mm_;
    if (g > half_gap_mm_ || g < -half_gap_mm_) {
      // The screw meets the nut: a plastic impact, momentum shared.
      const double m_rotor = j_rotor_ / (r_m_per_rad_ * r_m_per_rad_);  // rotor as an equivalent mass, kg
      const double v_rotor = w_ / spm_;
      const double v = (m_rotor * v_rotor + p_.moving_mass_kg * v_mm_s_) / (m_rotor + p_.moving_mass_kg);
      v_mm_s_ = v;
      w_ = v * spm_;
      x_mm_ = q_ / spm_ - std::clamp(g, -half_gap_mm_, half_gap_mm_);
    }
  }

  // Lost steps: the rotor sits in another equilibrium than the field's.
  const double period_usteps = 4.0 * microsteps_;
  const auto slip = static_cast<std::int64_t>(std::llround((static_cast<double>(count_) - q_) / period_usteps));
  if (slip != slip_periods_) {
    const std::int64_t d = slip - slip_periods_;
    steps_lost_ += static_cast<std::uint64_t>(d < 0 ? -d : d) * static_cast<std::uint64_t>(period_usteps);
    slip_periods_ = slip;
    if (!first_slip_.seen) {
      first_slip_ = SlipRecord{.seen = true,
                               .t_s = t_s,
                               .lag_full_steps = lag_full_steps(),
                               .field_rate_mm_s = field_rate_ / spm_,
                               .rotor_speed_mm_s = w_ / spm_,
                               .motor_mm = motor_mm(),
                               .table_mm = table_mm(),
                               .schedule_target_mm = sched_s1_ / spm_ + origin_mm_,
                               .schedule_end_s = sched_t1_s_};
    }
  }
}

}  // namespace telemill::machine_site
