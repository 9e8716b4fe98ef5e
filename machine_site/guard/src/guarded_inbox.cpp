#include "telemill/machine_site/guarded_inbox.hpp"

#include <cmath>

#include "telemill/core/speed_limit.hpp"

namespace telemill::machine_site {

namespace {
// Periods the core could accept at all: a stream of another period is
// refused there (bad_period) before anything plays.
constexpr std::int64_t kMinPeriod_ns = 100'000;         // 10 kHz
constexpr std::int64_t kMaxPeriod_ns = 10'000'000'000;  // 0.1 Hz
// The stop is computed in closed form, the core's hold iterates the brake
// steps: lengthen the move checked by far more than their rounding.
constexpr double kStopMarginRel = 1e-9;
constexpr double kStopMargin_mm = 1e-9;
}  // namespace

GuardedInbox::GuardedInbox(MachineCore& core, PartGuard& guard, const MachineProfile& profile)
    : core_(core), guard_(guard), v_max_mm_s_(profile.max_speed_mm_s()), a_max_mm_s2_(profile.max_accel_mm_s2()) {}

MachinePoint GuardedInbox::braking_stop(const MachinePoint& from, const MachinePoint& to,
                                        std::int64_t period_ns) const noexcept {
  const Eigen::Vector3d s = to.v - from.v;
  const double len = s.norm();
  if (!(len > 0.0) || !std::isfinite(len) || period_ns < kMinPeriod_ns || period_ns > kMaxPeriod_ns) return to;
  const StepLimits lim = make_step_limits(v_max_mm_s_, a_max_mm_s2_, static_cast<double>(period_ns) / 1e9);
  const Eigen::Vector3d u = s / len;
  const double dstep = along_limit(u, lim.max_dstep_mm);
  if (!(dstep > 0.0)) return to;
  const double brake = braking_distance_mm(len, dstep);
  return MachinePoint(Eigen::Vector3d(to.v + u * (brake * (1.0 + kStopMarginRel) + kStopMargin_mm)));
}

GuardedInbox::Slot* GuardedInbox::find(const Key& k) noexcept {
  for (Slot& s : slots_) {
    if (s.used != 0 && s.key == k) return &s;
  }
  return nullptr;
}

GuardedInbox::Slot& GuardedInbox::take_slot(const Key& k) noexcept {
  Slot* oldest = &slots_[0];
  for (Slot& s : slots_) {
    if (s.used == 0) {
      oldest = &s;
      break;
    }
    if (s.used < oldest->used) oldest = &s;
  }
  if (oldest->used != 0) {
    // Its stream may still go on: remember that its last point is gone.
    forgotten_[forgotten_next_] = oldest->key;
    forgotten_next_ = (forgotten_next_ + 1) % kForgotten;
    forgotten_count_ = std::min(forgotten_count_ + 1, kForgotten);
  }
  oldest->key = k;
  oldest->used = 0;
  return *oldest;
}

bool GuardedInbox::forgotten(const Key& k) const noexcept {
  for (std::size_t i = 0; i < forgotten_count_; ++i) {
    if (forgotten_[i] == k) return true;
  }
  return false;
}

void GuardedInbox::refuse(const Setpoint& sp, MonoTime rx, const GuardRefusal& rec) noexcept {
  refused_.fetch_add(1, std::memory_order_relaxed);
  core_.on_setpoint_refused(sp, Reason::inside_stencil, rx);
  if (!log_.try_push(rec)) log_overflow_.fetch_add(1, std::memory_order_relaxed);
}

void GuardedInbox::on_setpoint(const Setpoint& sp, MonoTime rx_time) noexcept {
  checked_.fetch_add(1, std::memory_order_relaxed);
  const Key key{sp.origin, sp.session_id};
  GuardRefusal rec;
  rec.session_id = sp.session_id;
  rec.sequence = sp.sequence;
  rec.to_M = sp.p_M;
  rec.rx = rx_time;
  Slot* slot = find(key);
  GuardVerdict v;
  if (slot == nullptr) {
    if (forgotten(key)) {
      // A continuation whose previous point was dropped: its move cannot be
      // checked, so it is not played.
      forgotten_refused_.fetch_add(1, std::memory_order_relaxed);
      rec.from_M = rec.stop_M = sp.p_M;
      rec.hit = GuardHit::unknown_previous;
      rec.depth_mm = std::nan("");
      refuse(sp, rx_time, rec);
      return;
    }
    first_points_.fetch_add(1, std::memory_order_relaxed);
    rec.first_point = true;
    rec.from_M = rec.stop_M = sp.p_M;
    v = guard_.check_point(sp.p_M);
  } else {
    rec.from_M = slot->last_M;
    rec.stop_M = braking_stop(slot->last_M, sp.p_M, sp.period_ns);
    v = guard_.check_move(slot->last_M, rec.stop_M);
  }
  if (v.enters()) {
    rec.hit = v.hit;
    rec.depth_mm = v.depth_mm;
    refuse(sp, rx_time, rec);
    return;
  }
  if (slot == nullptr) slot = &take_slot(key);
  slot->last_M = sp.p_M;
  slot->used = ++clock_;
  passed_.fetch_add(1, std::memory_order_relaxed);
  core_.on_setpoint(sp, rx_time);
}

GuardCounts GuardedInbox::counts() const noexcept {
  GuardCounts c;
  c.checked = checked_.load(std::memory_order_relaxed);
  c.passed = passed_.load(std::memory_order_relaxed);
  c.refused = refused_.load(std::memory_order_relaxed);
  c.first_points = first_points_.load(std::memory_order_relaxed);
  c.forgotten = forgotten_refused_.load(std::memory_order_relaxed);
  c.log_overflow = log_overflow_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace telemill::machine_site
