#pragma once
// Example backend for a real device through a vendor SDK (via sdk_shim.hpp).
// Shows what every real backend does: open at set-up (throwing a clear error
// when the device is absent), convert units and frames at the edge (SDK
// metres in the device frame -> haptic millimetres), stamp samples with the
// station clock, and report SDK errors as Status::device_fault.

#include <array>
#include <string>

#include "telemill/operator_station/device.hpp"
#include "telemill/operator_station/sdk_shim.hpp"

namespace telemill {

class SdkDevice final : public HapticDevice {
 public:
  // Throws std::runtime_error("haptic SDK: cannot open '<name>': <vendor message>").
  SdkDevice(const Clock& clock, const std::string& name, double max_force_n, DeviceTiming timing = {});
  ~SdkDevice() override;
  std::string describe() const override;

 protected:
  Status backend_read(MonoTime now, DeviceSample& out) noexcept override;
  Status backend_write(const HapticForce& f_H, MonoTime now) noexcept override;

 private:
  tm_sdk_device* dev_{nullptr};
  std::string name_;
  std::string model_;
};

}  // namespace telemill
