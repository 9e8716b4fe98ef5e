#include "telemill/operator_station/sdk_device.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace telemill {

SdkDevice::SdkDevice(const Clock& clock, const std::string& name, double max_force_n, DeviceTiming timing)
    : HapticDevice(clock, max_force_n, timing), name_(name) {
  const int rc = tm_sdk_open(name.c_str(), &dev_);
  if (rc != 0 || dev_ == nullptr) {
    throw std::runtime_error("haptic SDK: cannot open '" + name + "': " + tm_sdk_error_string(rc));
  }
  tm_sdk_info info{};
  if (tm_sdk_info_get(dev_, &info) == 0) {
    model_ = std::string(info.model, strnlen(info.model, sizeof(info.model)));
    // Never command more than the hardware says it can give.
    if (info.max_force_n > 0.0 && info.max_force_n < max_force_n) {
      tm_sdk_close(dev_);
      dev_ = nullptr;
      throw std::runtime_error("haptic SDK: device '" + name + "' reports max force " +
                               std::to_string(info.max_force_n) + " N, below the profile's " +
                               std::to_string(max_force_n) + " N: use a matching device profile");
    }
  }
}

SdkDevice::~SdkDevice() {
  if (dev_ != nullptr) {
    const double zero[3] = {0.0, 0.0, 0.0};
    tm_sdk_set_force(dev_, zero);  // never leave a force applied
    tm_sdk_close(dev_);
  }
}

std::string SdkDevice::describe() const {
  return "SDK device '" + name_ + "' (" + model_ + ")";
}

Status SdkDevice::backend_read(MonoTime now, DeviceSample& out) noexcept {
  double p_m[3];
  double v_m_s[3];
  double t_dev_s = 0.0;
  if (tm_sdk_get_state(dev_, p_m, v_m_s, &t_dev_s) != 0) return Status::device_fault;
  // Metres in the device frame -> haptic millimetres. (A device whose axes
  // differ from ours permutes them here, at the edge, and nowhere else.)
  out.p_H = HapticPoint(p_m[0] * 1e3, p_m[1] * 1e3, p_m[2] * 1e3);
  out.v_H = HapticVec(v_m_s[0] * 1e3, v_m_s[1] * 1e3, v_m_s[2] * 1e3);
  // The SDK's own clock is not ours: stamp with the station clock. A stalled
  // servo thread shows up as an unchanged device time, which a real port
  // turns into Status::timeout after DeviceTiming::stale_after_s.
  out.t = now;
  return Status::ok;
}

Status SdkDevice::backend_write(const HapticForce& f_H, MonoTime) noexcept {
  const double f[3] = {f_H.x(), f_H.y(), f_H.z()};
  return tm_sdk_set_force(dev_, f) == 0 ? Status::ok : Status::device_fault;
}

}  // namespace telemill
