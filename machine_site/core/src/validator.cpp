#include "telemill/machine_site/validator.hpp"

#include <cmath>

namespace telemill::machine_site {
namespace {

// Limits are "<="; a stream planned exactly at the limit must pass although
// its period travels as whole nanoseconds (1/30 s is 33333333 ns, 1e-8 off),
// so allow 1 ppm and 1e-9 mm: far below one motor step.
constexpr double kRelSlack = 1e-6;
constexpr double kAbsSlackMm = 1e-9;

bool within(double value, double limit) {
  return std::fabs(value) <= limit * (1.0 + kRelSlack) + kAbsSlackMm;
}

}  // namespace

StreamLimits StreamLimits::from(const CoreConfig& cfg, const MachineProfile& profile) {
  StreamLimits l;
  l.machine_id = cfg.machine_id;
  for (std::size_t i = 0; i < 3; ++i) {
    const AxisProfile& a = profile.axis[i];
    l.min_mm[i] = a.min_mm;
    l.max_mm[i] = a.max_mm;
    l.v_max_mm_s[i] = a.max_speed_mm_s;
    l.a_max_mm_s2[i] = a.max_accel_mm_s2;
    l.jump_tolerance_mm[i] = cfg.jump_tolerance_steps / a.steps_per_mm;
  }
  const double min_period_s = cfg.min_period_s > 0.0 ? cfg.min_period_s : 1.0 / cfg.servo_rate_hz;
  l.min_period_ns = seconds_to_nanos(min_period_s).count();
  l.max_period_ns = seconds_to_nanos(cfg.max_period_s).count();
  l.period_tolerance = cfg.period_tolerance;
  return l;
}

Reason SetpointValidator::check_content(const Setpoint& sp) const noexcept {
  if (sp.machine_id != lim_.machine_id) return Reason::wrong_machine;
  if (!sp.p_M.all_finite() || !std::isfinite(sp.spindle_rpm)) return Reason::non_finite;
  if (sp.period_ns < lim_.min_period_ns || sp.period_ns > lim_.max_period_ns) return Reason::bad_period;
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (sp.p_M[i] < lim_.min_mm[u] || sp.p_M[i] > lim_.max_mm[u]) return Reason::outside_envelope;
  }
  return Reason::none;
}

Reason SetpointValidator::check_start(const Setpoint& sp, const MachinePoint& machine_p_M) const noexcept {
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(sp.p_M[i] - machine_p_M[i]) > lim_.jump_tolerance_mm[static_cast<std::size_t>(i)]) {
      return Reason::jump_at_stream_start;
    }
  }
  return Reason::none;
}

bool SetpointValidator::lateness_ns(const Setpoint& sp, MonoTime rx, std::int64_t& out) const noexcept {
  // late = (rx - t0) - (src - src0); every difference checked, the inputs are untrusted.
  std::int64_t since_first_rx = 0;
  std::int64_t since_first_src = 0;
  if (__builtin_sub_overflow(rx.ns, t0_ns_, &since_first_rx)) return false;
  if (__builtin_sub_overflow(sp.source_time_ns, src0_ns_, &since_first_src)) return false;
  return !__builtin_sub_overflow(since_first_rx, since_first_src, &out);
}

Reason SetpointValidator::check_next(const Setpoint& sp, MonoTime rx) const noexcept {
  if (!active_ || sp.session_id != session_) return Reason::wrong_session;
  if (sp.sequence <= last_seq_) return Reason::sequence_not_increasing;
  if (sp.sequence != last_seq_ + 1) return Reason::sequence_gap;
  if (sp.period_ns != period_ns_) return Reason::bad_period;

  std::int64_t dt_ns = 0;
  if (__builtin_sub_overflow(sp.source_time_ns, last_src_ns_, &dt_ns)) return Reason::bad_period;
  if (dt_ns <= 0) return Reason::bad_period;  // (checked first: dt - period cannot overflow then)
  const double dev = std::fabs(static_cast<double>(dt_ns - period_ns_));
  if (dev > lim_.period_tolerance * static_cast<double>(period_ns_)) return Reason::bad_period;

  std::int64_t late_ns = 0;
  if (!lateness_ns(sp, rx, late_ns)) return Reason::bad_period;
  if (late_ns > stale_after_ns_) return Reason::stale;

  // The machine will execute this step over dt (source-time spacing), so that
  // is the time the speed and acceleration limits apply to.
  const double dt_s = static_cast<double>(dt_ns) * 1e-9;
  const double dt_last_s = static_cast<double>(last_dt_ns_) * 1e-9;
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double step_mm = sp.p_M[i] - last_p_M_[i];
    if (!within(step_mm, lim_.v_max_mm_s[u] * dt_s)) return Reason::over_speed;
  }
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double v_new = (sp.p_M[i] - last_p_M_[i]) / dt_s;
    const double v_old = (last_p_M_[i] - prev_p_M_[i]) / dt_last_s;
    // For equal spacing this is |Δ²p| <= a_max T².
    const double dv_limit = lim_.a_max_mm_s2[u] * 0.5 * (dt_s + dt_last_s);
    if (!within((v_new - v_old) * dt_s, dv_limit * dt_s)) return Reason::over_accel;
  }
  return Reason::none;
}

void SetpointValidator::begin(const Setpoint& sp, MonoTime rx, std::int64_t stale_after_ns) noexcept {
  active_ = true;
  session_ = sp.session_id;
  retire(sp.session_id);
  period_ns_ = sp.period_ns;
  t0_ns_ = rx.ns;
  src0_ns_ = sp.source_time_ns;
  stale_after_ns_ = stale_after_ns;
  max_late_ns_ = 0;
  last_seq_ = sp.sequence;
  last_src_ns_ = sp.source_time_ns;
  last_dt_ns_ = sp.period_ns;
  last_p_M_ = sp.p_M;
  prev_p_M_ = sp.p_M;  // the machine is at rest before a stream: implicit previous point
}

void SetpointValidator::accept(const Setpoint& sp) noexcept {
  last_dt_ns_ = sp.source_time_ns - last_src_ns_;
  prev_p_M_ = last_p_M_;
  last_p_M_ = sp.p_M;
  last_seq_ = sp.sequence;
  last_src_ns_ = sp.source_time_ns;
}

void SetpointValidator::end() noexcept {
  active_ = false;
}

}  // namespace telemill::machine_site
