// libFuzzer target for the profile parsers. Arbitrary bytes must either
// parse into a profile that satisfies every documented invariant or raise
// ProfileError; anything else (a crash, another exception, a profile that
// breaks an invariant) is a finding.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "telemill/core/profile.hpp"

namespace {

void check(bool ok) {
  if (!ok) __builtin_trap();
}

void check_machine(const telemill::MachineProfile& p) {
  check(!p.name.empty());
  check(std::isfinite(p.update_rate_hz) && p.update_rate_hz > 0.0);
  check(std::isfinite(p.haptic_scale) && p.haptic_scale > 0.0);
  for (const auto& a : p.axis) {
    check(std::isfinite(a.min_mm) && std::isfinite(a.max_mm) && a.min_mm < a.max_mm);
    check(a.max_mm - a.min_mm <= a.travel_mm);
    check(a.max_speed_mm_s > 0.0 && a.max_accel_mm_s2 > 0.0 && a.steps_per_mm > 0.0);
    check(a.backlash_mm >= 0.0);
  }
}

void check_device(const telemill::DeviceProfile& d) {
  check(!d.name.empty());
  check(d.max_force_n > 0.0 && d.max_stiffness_n_per_m > 0.0 && d.max_damping_n_s_per_m >= 0.0);
  check(d.grip_weight_n >= 0.0 && d.grip_weight_n < d.max_force_n);
  check((d.workspace_mm.array() > 0.0).all());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    check_machine(telemill::parse_machine_profile(text, "fuzz.toml"));
  } catch (const telemill::ProfileError&) {
  }
  try {
    check_device(telemill::parse_device_profile(text, "fuzz.toml"));
  } catch (const telemill::ProfileError&) {
  }
  return 0;
}
