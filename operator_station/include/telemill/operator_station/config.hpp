#pragma once
// Operator-station configuration, validated once at set-up. Every error
// names the key and the value that is wrong.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/core/virtual_tool.hpp"

namespace telemill {

class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct StationConfig {
  MachineProfile machine;
  DeviceProfile device;
  ContactModel contact{ContactModel::sliding};
  double haptic_rate_hz{1000.0};
  double analysis_rate_hz{0.0};    // 0: the machine profile's update rate
  double stiffness_n_per_m{-1.0};  // < 0: the device profile's stable stiffness
  double damping_n_s_per_m{-1.0};  // < 0: the device profile's damping
  double scale{0.0};               // 0: the machine profile's haptic scale
  std::uint32_t machine_id{1};
  std::filesystem::path record_dir;  // empty: no recording
  bool realtime_priority{true};      // try SCHED_FIFO and mlockall in real time
  int haptic_priority{80};
  int analysis_priority{70};
  // Hold until the machine reports its position and anchor there (a real
  // machine); false starts the virtual tool at the given start point.
  bool anchor_on_first_status{false};
  std::size_t haptic_ring{1u << 15};
  std::size_t analysis_ring{1u << 12};

  double effective_analysis_rate_hz() const;
  double effective_scale() const;
  // Throws ConfigError("<key>: <value>: <why>").
  void validate() const;
};

std::string to_string(ContactModel c);
ContactModel contact_model_from_string(const std::string& s);  // throws ConfigError

}  // namespace telemill
