#include "telemill/operator_station/config.hpp"

#include <cmath>
#include <sstream>

namespace telemill {
namespace {

[[noreturn]] void bad(const std::string& key, double value, const std::string& why) {
  std::ostringstream os;
  os << key << ": " << value << ": " << why;
  throw ConfigError(os.str());
}

}  // namespace

double StationConfig::effective_analysis_rate_hz() const {
  return analysis_rate_hz > 0.0 ? analysis_rate_hz : machine.update_rate_hz;
}

double StationConfig::effective_scale() const {
  return scale > 0.0 ? scale : machine.haptic_scale;
}

void StationConfig::validate() const {
  if (!std::isfinite(haptic_rate_hz) || haptic_rate_hz < 100.0 || haptic_rate_hz > 10000.0) {
    bad("haptic_rate_hz", haptic_rate_hz, "must be in [100, 10000] Hz");
  }
  const double fa = effective_analysis_rate_hz();
  if (!std::isfinite(fa) || fa <= 0.0 || fa > 1000.0) {
    bad("analysis_rate_hz", fa, "must be in (0, 1000] Hz (0 takes the machine profile's update rate)");
  }
  if (fa > haptic_rate_hz) bad("analysis_rate_hz", fa, "must not exceed haptic_rate_hz");
  if (!std::isfinite(analysis_rate_hz) || analysis_rate_hz < 0.0) {
    bad("analysis_rate_hz", analysis_rate_hz, "must be finite and >= 0");
  }
  const double s = effective_scale();
  if (!std::isfinite(scale) || scale < 0.0 || !std::isfinite(s) || s <= 0.0) {
    bad("scale", s, "haptic-to-machine scale must be finite and > 0");
  }
  if (!std::isfinite(stiffness_n_per_m)) bad("stiffness_n_per_m", stiffness_n_per_m, "must be finite");
  if (!std::isfinite(damping_n_s_per_m)) bad("damping_n_s_per_m", damping_n_s_per_m, "must be finite");
  if (!std::isfinite(device.max_force_n) || device.max_force_n <= 0.0) {
    bad("device '" + device.name + "' max_force_n", device.max_force_n, "must be > 0");
  }
  if (haptic_priority < 0 || haptic_priority > 99) bad("haptic_priority", haptic_priority, "must be in [0, 99]");
  if (analysis_priority < 0 || analysis_priority > 99) {
    bad("analysis_priority", analysis_priority, "must be in [0, 99]");
  }
  if (haptic_ring < 1024) bad("haptic_ring", static_cast<double>(haptic_ring), "must be >= 1024 samples");
  if (analysis_ring < 64) bad("analysis_ring", static_cast<double>(analysis_ring), "must be >= 64 samples");
}

std::string to_string(ContactModel c) {
  return c == ContactModel::sticking ? "sticking" : "sliding";
}

ContactModel contact_model_from_string(const std::string& s) {
  if (s == "sticking") return ContactModel::sticking;
  if (s == "sliding") return ContactModel::sliding;
  throw ConfigError("contact: '" + s + "': must be 'sliding' or 'sticking'");
}

}  // namespace telemill
