#pragma once
// One interface for every haptic device: the simulated operator, replay of a
// recording, and real devices through their vendor SDK.
//
// The loop calls the non-virtual read()/write(); they time and check the
// backend calls, so every backend gets the same fault handling:
//  - a backend error, a non-finite position or velocity, a sample older than
//    `stale_after_s`, or a backend call that blocked longer than
//    `call_fault_s` is a fault: read() returns the status and leaves `out`
//    unchanged. A call over `call_budget_s` but under `call_fault_s` is
//    only counted (slow_calls): its data is good, the loop was late;
//  - write() clips the force to the device's limit and refuses a non-finite
//    force (it sends zero instead).
// On a fault the haptic loop commands zero force and the analysis loop holds
// the virtual tool.
//
// Timing contract for a backend (see docs/operator_station.md): both calls
// run on the haptic thread once per haptic period, must not block on I/O
// longer than call_budget_s (default 100 µs), must not allocate or lock, and
// must be noexcept. A backend with its own servo thread (most vendor SDKs)
// exchanges data with it through atomics or its SDK's synchronous call.

#include <cstdint>
#include <string>

#include "telemill/core/clock.hpp"
#include "telemill/core/frames.hpp"
#include "telemill/core/status.hpp"

namespace telemill {

struct DeviceSample {
  HapticPoint p_H{};  // grip position, haptic space, mm
  HapticVec v_H{};    // grip velocity, mm/s
  MonoTime t{};       // when the backend sampled it (station clock)
  bool button{false};
};

struct DeviceTiming {
  double call_budget_s{100e-6};  // longest acceptable backend call (longer ones are counted)
  double call_fault_s{2e-3};     // a call blocking this long means the device stopped answering
  double stale_after_s{5e-3};    // a sample older than this means the device stopped answering
};

struct DeviceCounters {
  std::uint64_t reads{0};
  std::uint64_t writes{0};
  std::uint64_t faults{0};  // reads that returned non-ok
  std::uint64_t non_finite{0};
  std::uint64_t timeouts{0};
  std::uint64_t slow_calls{0};     // backend calls over call_budget_s
  std::uint64_t force_clipped{0};  // writes whose force was clipped to the limit
  std::uint64_t force_refused{0};  // non-finite forces replaced by zero
};

class HapticDevice {
 public:
  HapticDevice(const Clock& clock, double max_force_n, DeviceTiming timing = {});
  virtual ~HapticDevice() = default;
  HapticDevice(const HapticDevice&) = delete;
  HapticDevice& operator=(const HapticDevice&) = delete;

  Status read(MonoTime now, DeviceSample& out) noexcept;
  // Sends f_H (newtons, haptic space), clipped to max_force_n.
  Status write(const HapticForce& f_H, MonoTime now) noexcept;
  Status zero_force(MonoTime now) noexcept { return write(HapticForce{}, now); }

  double max_force_n() const noexcept { return max_force_n_; }
  const DeviceTiming& timing() const noexcept { return timing_; }
  const DeviceCounters& counters() const noexcept { return counters_; }
  // Force last handed to the backend (after clipping).
  const HapticForce& last_force_H() const noexcept { return last_force_H_; }

  virtual std::string describe() const = 0;

 protected:
  virtual Status backend_read(MonoTime now, DeviceSample& out) noexcept = 0;
  virtual Status backend_write(const HapticForce& f_H, MonoTime now) noexcept = 0;

 private:
  const Clock& clock_;
  double max_force_n_;
  DeviceTiming timing_;
  DeviceCounters counters_{};
  HapticForce last_force_H_{};
};

}  // namespace telemill
