#pragma once
// Parameters of the simulated stepper mill, per axis, from
// config/drives/<profile>.toml. Parsed and validated once at set-up; a bad
// file throws DriveConfigError("<file>: <key>: <what is wrong>").

#include <array>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

#include "telemill/core/profile.hpp"

namespace telemill::machine_site {

class DriveConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct StepperAxisParams {
  // motor
  int full_steps_per_rev{200};
  int microsteps{4};
  double holding_torque_nm{0.0};
  double corner_speed_rev_s{0.0};  // pull-out torque is flat below, falls as 1/speed above
  double rotor_inertia_kg_m2{0.0};
  double slip_damping_nm_s_per_rad{0.0};     // damps the rotor's swing about the field
  double viscous_damping_nm_s_per_rad{0.0};  // bearings, absolute speed
  // mechanics
  double lead_mm{0.0};
  double moving_mass_kg{0.0};
  double friction_n{0.0};  // Coulomb friction of the slide (gibs, nut)
  double screw_efficiency{1.0};
  double backlash_mm{0.0};  // the real gap between screw and nut

  double steps_per_mm() const { return static_cast<double>(full_steps_per_rev * microsteps) / lead_mm; }
};

struct SimDriveConfig {
  std::string name;
  std::string source;  // file or "<string>" it came from
  double physics_rate_hz{50000.0};
  std::array<StepperAxisParams, 3> axis{};
};

SimDriveConfig parse_drive_config(std::string_view toml_text, const std::string& source_name,
                                  const MachineProfile& profile);
SimDriveConfig load_drive_config(const std::filesystem::path& file, const MachineProfile& profile);
// config/drives/<profile name>.toml under the shipped config directory.
std::filesystem::path default_drive_file(const MachineProfile& profile);
// Checks a config built in code the same way a file is checked.
void validate_drive_config(const SimDriveConfig& cfg, const MachineProfile& profile);

}  // namespace telemill::machine_site
