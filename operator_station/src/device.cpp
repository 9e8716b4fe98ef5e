#include "telemill/operator_station/device.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace telemill {

HapticDevice::HapticDevice(const Clock& clock, double max_force_n, DeviceTiming timing)
    : clock_(clock), max_force_n_(max_force_n), timing_(timing) {
  if (!std::isfinite(max_force_n) || max_force_n <= 0.0) {
    throw std::invalid_argument("device max_force_n must be finite and > 0, got " + std::to_string(max_force_n));
  }
  if (!std::isfinite(timing.call_budget_s) || timing.call_budget_s <= 0.0 || !std::isfinite(timing.stale_after_s) ||
      timing.stale_after_s <= 0.0 || !std::isfinite(timing.call_fault_s) ||
      timing.call_fault_s < timing.call_budget_s) {
    throw std::invalid_argument(
        "device timing: call_budget_s, call_fault_s and stale_after_s must be finite and > 0, "
        "call_fault_s >= call_budget_s");
  }
}

Status HapticDevice::read(MonoTime now, DeviceSample& out) noexcept {
  ++counters_.reads;
  DeviceSample s{};
  const MonoTime before = clock_.now();
  Status st = backend_read(now, s);
  const double call_s = to_seconds(clock_.now() - before);
  if (st == Status::ok) {
    if (!s.p_H.all_finite() || !s.v_H.all_finite()) {
      st = Status::non_finite_input;
      ++counters_.non_finite;
    } else if (call_s > timing_.call_fault_s || to_seconds(now - s.t) > timing_.stale_after_s) {
      // Either the call itself blocked, or the backend keeps handing back an
      // old sample: both mean the device is not answering in time.
      st = Status::timeout;
      ++counters_.timeouts;
    } else if (call_s > timing_.call_budget_s) {
      ++counters_.slow_calls;  // late, but the sample is fresh and valid
    }
  } else if (st == Status::timeout) {
    ++counters_.timeouts;
  }
  if (st != Status::ok) {
    ++counters_.faults;
    return st;
  }
  out = s;
  return Status::ok;
}

Status HapticDevice::write(const HapticForce& f_H, MonoTime now) noexcept {
  ++counters_.writes;
  HapticForce f = f_H;
  Status st = Status::ok;
  if (!f.all_finite()) {
    f = HapticForce{};
    ++counters_.force_refused;
    st = Status::non_finite_input;
  }
  const double mag = f.norm();
  if (mag > max_force_n_) {
    f = f * (max_force_n_ / mag);
    ++counters_.force_clipped;
  }
  last_force_H_ = f;
  const Status bst = backend_write(f, now);
  return st != Status::ok ? st : bst;
}

}  // namespace telemill
