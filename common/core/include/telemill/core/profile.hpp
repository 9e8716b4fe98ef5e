#pragma once
// Machine and haptic-device profiles: the numbers every loop is bounded by.
// Loaded from TOML under config/ and validated once, at set-up; a bad file
// throws ProfileError naming the file and the key.

#include <array>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "telemill/core/frames.hpp"

namespace telemill {

class ProfileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct AxisProfile {
  double min_mm{0.0};  // envelope (soft limits) of the tool tip, machine space
  double max_mm{0.0};
  double travel_mm{0.0};  // full mechanical travel, for reference
  double max_speed_mm_s{0.0};
  double max_accel_mm_s2{0.0};
  double steps_per_mm{0.0};
  double backlash_mm{0.0};
};

struct MachineProfile {
  std::string name;
  std::string description;
  std::array<AxisProfile, 3> axis{};  // x, y, z
  double update_rate_hz{0.0};         // rate the machine accepts setpoints (analysis loop default)
  double haptic_scale{1.0};           // haptic mm per machine mm
  double spindle_max_rpm{0.0};

  double update_period_s() const { return 1.0 / update_rate_hz; }
  Eigen::Vector3d max_speed_mm_s() const;
  Eigen::Vector3d max_accel_mm_s2() const;
  MachinePoint envelope_min_M() const;
  MachinePoint envelope_max_M() const;
  bool inside_envelope(const MachinePoint& p_M, double tol_mm = 0.0) const;
};

struct DeviceProfile {
  std::string name;
  std::string description;
  double max_force_n{0.0};
  double max_stiffness_n_per_m{0.0};                      // largest stable coupling stiffness
  double max_damping_n_s_per_m{0.0};                      // largest stable coupling damping
  Eigen::Vector3d workspace_mm{Eigen::Vector3d::Zero()};  // usable box, centred on the device origin
  double grip_weight_n{0.0};                              // buoyancy: weight of the grip to cancel
};

// Parses and validates; throws ProfileError("<file>: <key>: <what is wrong>").
MachineProfile load_machine_profile(const std::filesystem::path& file);
DeviceProfile load_device_profile(const std::filesystem::path& file);
MachineProfile parse_machine_profile(std::string_view toml_text, const std::string& source_name);
DeviceProfile parse_device_profile(std::string_view toml_text, const std::string& source_name);

// Looks a profile up by name in the shipped config directory (or a directory
// given by TELEMILL_CONFIG_DIR), e.g. "sherline-2001" -> config/machines/sherline-2001.toml.
std::filesystem::path config_dir();
MachineProfile machine_profile_by_name(const std::string& name);
DeviceProfile device_profile_by_name(const std::string& name);

}  // namespace telemill
