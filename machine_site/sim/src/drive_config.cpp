#include "telemill/machine_site/drive_config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>
#include <numbers>
#include <sstream>

namespace telemill::machine_site {
namespace {

constexpr std::array<const char*, 3> kAxisNames{"x", "y", "z"};
const std::initializer_list<std::string_view> kMotorKeys{"full_steps_per_rev",          "microsteps",
                                                         "holding_torque_nm",           "corner_speed_rev_s",
                                                         "rotor_inertia_kg_m2",         "slip_damping_nm_s_per_rad",
                                                         "viscous_damping_nm_s_per_rad"};
const std::initializer_list<std::string_view> kMechKeys{"lead_mm", "moving_mass_kg", "friction_n", "screw_efficiency",
                                                        "backlash_mm"};

std::string fmt(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// The key each value of one axis came from, as the user wrote it: a motor
// value given once under [motor] is reported as motor.KEY, not axis.x.KEY.
class KeyNames {
 public:
  explicit KeyNames(std::string axis_prefix) : prefix_(std::move(axis_prefix)) {}
  void set(std::string_view key, std::string written) { written_[std::string(key)] = std::move(written); }
  std::string operator()(std::string_view key) const {
    const auto it = written_.find(std::string(key));
    return it != written_.end() ? it->second : prefix_ + std::string(key);
  }
  const std::string& prefix() const { return prefix_; }

 private:
  std::string prefix_;
  std::map<std::string, std::string> written_;
};

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}
  [[noreturn]] void fail(std::string_view key, const std::string& what) const {
    throw DriveConfigError(source_ + ": " + std::string(key) + ": " + what);
  }
  void only(const toml::table& t, const std::string& prefix, std::initializer_list<std::string_view> a,
            std::initializer_list<std::string_view> b = {}) const {
    for (const auto& [k, v] : t) {
      bool known = false;
      for (auto s : a) known = known || s == k.str();
      for (auto s : b) known = known || s == k.str();
      if (!known) fail(prefix + std::string(k.str()), "unknown key");
    }
  }
  // A number from `primary`, else from `fallback` (may be null), else error
  // (or `dflt` when given).
  // `written`, if given, learns the key the value was read from.
  double number(const toml::table* primary, const toml::table* fallback, const std::string& prefix,
                std::string_view key, const double* dflt = nullptr, KeyNames* written = nullptr) const {
    const toml::node* n = primary ? primary->get(key) : nullptr;
    std::string where = prefix + std::string(key);
    if (n == nullptr && fallback != nullptr && fallback->get(key) != nullptr) {
      n = fallback->get(key);
      where = "motor." + std::string(key);
    }
    if (written != nullptr) written->set(key, where);
    if (n == nullptr) {
      if (dflt) return *dflt;
      fail(prefix + std::string(key), "missing (a number is required, here or in [motor])");
    }
    double v = 0.0;
    if (auto f = n->value<double>()) {
      v = *f;
    } else {
      fail(where, "must be a number");
    }
    if (!std::isfinite(v)) fail(where, "must be finite, got " + fmt(v));
    return v;
  }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

void check(const Reader& r, bool ok, const std::string& key, const std::string& what) {
  if (!ok) r.fail(key, what);
}

void validate_axis(const Reader& r, const StepperAxisParams& a, const KeyNames& key, const AxisProfile& prof,
                   const std::string& profile_name, double physics_rate_hz) {
  check(r, a.full_steps_per_rev >= 4 && a.full_steps_per_rev % 4 == 0 && a.full_steps_per_rev <= 1000,
        key("full_steps_per_rev"),
        "must be a multiple of 4 in [4, 1000] (hybrid steppers: 4 full steps per electrical period)");
  check(r, a.microsteps >= 1 && a.microsteps <= 256 && (a.microsteps & (a.microsteps - 1)) == 0, key("microsteps"),
        "must be a power of two in [1, 256]");
  check(r, a.holding_torque_nm > 0.0, key("holding_torque_nm"), "must be > 0");
  check(r, a.corner_speed_rev_s > 0.0, key("corner_speed_rev_s"), "must be > 0");
  check(r, a.rotor_inertia_kg_m2 > 0.0, key("rotor_inertia_kg_m2"), "must be > 0");
  check(r, a.slip_damping_nm_s_per_rad >= 0.0, key("slip_damping_nm_s_per_rad"), "must be >= 0");
  check(r, a.viscous_damping_nm_s_per_rad >= 0.0, key("viscous_damping_nm_s_per_rad"), "must be >= 0");
  check(r, a.lead_mm > 0.0, key("lead_mm"), "must be > 0");
  check(r, a.moving_mass_kg > 0.0, key("moving_mass_kg"), "must be > 0");
  check(r, a.friction_n >= 0.0, key("friction_n"), "must be >= 0");
  check(r, a.screw_efficiency > 0.0 && a.screw_efficiency <= 1.0, key("screw_efficiency"), "must be in (0, 1]");
  check(r, a.backlash_mm >= 0.0 && a.backlash_mm < a.lead_mm, key("backlash_mm"), "must be in [0, lead_mm)");
  // The machine profile's steps_per_mm is the one figure of the axis's
  // resolution (the station's guard, the validator and the path monitor use
  // it); the motor and screw must make exactly that step, or every move is
  // scaled wrongly. Exactly means: apart by less than half a step over the
  // axis's whole travel.
  const double spm = a.steps_per_mm();
  const double apart_steps = std::fabs(spm - prof.steps_per_mm) * prof.travel_mm;
  check(r, apart_steps < 0.5, key("lead_mm"),
        key("full_steps_per_rev") + " x " + key("microsteps") + " / " + key("lead_mm") + " = " +
            std::to_string(a.full_steps_per_rev) + " x " + std::to_string(a.microsteps) + " / " + fmt(a.lead_mm) +
            " = " + fmt(spm) + " steps/mm, but machine profile '" + profile_name + "' says steps_per_mm = " +
            fmt(prof.steps_per_mm) + ": " + fmt(apart_steps) + " steps apart over the axis's " + fmt(prof.travel_mm) +
            " mm of travel (less than 0.5 needed); make the profile's steps_per_mm what the drive makes");
  // Explicit integration of the rotor is stable and accurate only when a
  // physics step is short against the rotor's natural period.
  const double n_r = a.full_steps_per_rev / 4.0;
  const double omega_n = std::sqrt(a.holding_torque_nm * n_r / a.rotor_inertia_kg_m2);
  check(r, omega_n / physics_rate_hz <= 0.2, "drive.physics_rate_hz",
        "too low for " + key.prefix() + "motor: natural frequency " + fmt(omega_n / (2.0 * std::numbers::pi)) +
            " Hz needs >= " + fmt(omega_n / 0.2) + " Hz");
}

void validate_rate(const Reader& r, const SimDriveConfig& cfg) {
  check(r, std::isfinite(cfg.physics_rate_hz) && cfg.physics_rate_hz >= 1000.0 && cfg.physics_rate_hz <= 1e7,
        "drive.physics_rate_hz", "must be in [1e3, 1e7]");
}

}  // namespace

void validate_drive_config(const SimDriveConfig& cfg, const MachineProfile& profile) {
  const Reader r(cfg.source.empty() ? std::string("<drive config>") : cfg.source);
  validate_rate(r, cfg);
  for (std::size_t i = 0; i < 3; ++i) {
    const KeyNames key("axis." + std::string(kAxisNames[i]) + ".");
    validate_axis(r, cfg.axis[i], key, profile.axis[i], profile.name, cfg.physics_rate_hz);
  }
}

SimDriveConfig parse_drive_config(std::string_view toml_text, const std::string& source_name,
                                  const MachineProfile& profile) {
  const Reader r(source_name);
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw DriveConfigError(source_name + ": (syntax, line " + std::to_string(e.source().begin.line) +
                           "): " + std::string(e.description()));
  }
  r.only(root, "", {"drive", "motor", "axis"});
  SimDriveConfig cfg;
  cfg.source = source_name;
  const toml::table* drive = root["drive"].as_table();
  if (drive == nullptr) r.fail("drive", "missing (a table is required)");
  r.only(*drive, "drive.", {"name", "description", "physics_rate_hz"});
  cfg.name = drive->get("name") && drive->get("name")->value<std::string>() ? *drive->get("name")->value<std::string>()
                                                                            : profile.name;
  cfg.physics_rate_hz = r.number(drive, nullptr, "drive.", "physics_rate_hz");
  const toml::table* motor = root["motor"].as_table();
  if (motor) r.only(*motor, "motor.", kMotorKeys);
  const toml::table* axes = root["axis"].as_table();
  if (axes == nullptr) r.fail("axis", "missing (tables axis.x, axis.y, axis.z are required)");
  r.only(*axes, "axis.", {"x", "y", "z"});
  std::array<KeyNames, 3> keys{KeyNames("axis.x."), KeyNames("axis.y."), KeyNames("axis.z.")};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string p = "axis." + std::string(kAxisNames[i]) + ".";
    const toml::table* t = (*axes)[kAxisNames[i]].as_table();
    if (t == nullptr) r.fail("axis." + std::string(kAxisNames[i]), "missing (a table is required)");
    r.only(*t, p, kMotorKeys, kMechKeys);
    StepperAxisParams& a = cfg.axis[i];
    KeyNames& key = keys[i];
    const double fs = r.number(t, motor, p, "full_steps_per_rev", nullptr, &key);
    const double ms = r.number(t, motor, p, "microsteps", nullptr, &key);
    check(r, fs == std::floor(fs) && fs > 0 && fs < 1e4, key("full_steps_per_rev"), "must be a positive integer");
    check(r, ms == std::floor(ms) && ms > 0 && ms < 1e4, key("microsteps"), "must be a positive integer");
    a.full_steps_per_rev = static_cast<int>(fs);
    a.microsteps = static_cast<int>(ms);
    a.holding_torque_nm = r.number(t, motor, p, "holding_torque_nm", nullptr, &key);
    a.corner_speed_rev_s = r.number(t, motor, p, "corner_speed_rev_s", nullptr, &key);
    a.rotor_inertia_kg_m2 = r.number(t, motor, p, "rotor_inertia_kg_m2", nullptr, &key);
    a.slip_damping_nm_s_per_rad = r.number(t, motor, p, "slip_damping_nm_s_per_rad", nullptr, &key);
    a.viscous_damping_nm_s_per_rad = r.number(t, motor, p, "viscous_damping_nm_s_per_rad", nullptr, &key);
    a.lead_mm = r.number(t, nullptr, p, "lead_mm");
    a.moving_mass_kg = r.number(t, nullptr, p, "moving_mass_kg");
    a.friction_n = r.number(t, nullptr, p, "friction_n");
    a.screw_efficiency = r.number(t, nullptr, p, "screw_efficiency");
    const double profile_backlash = profile.axis[i].backlash_mm;
    a.backlash_mm = r.number(t, nullptr, p, "backlash_mm", &profile_backlash);
  }
  validate_rate(r, cfg);
  for (std::size_t i = 0; i < 3; ++i) {
    validate_axis(r, cfg.axis[i], keys[i], profile.axis[i], profile.name, cfg.physics_rate_hz);
  }
  return cfg;
}

SimDriveConfig load_drive_config(const std::filesystem::path& file, const MachineProfile& profile) {
  std::ifstream in(file);
  if (!in) throw DriveConfigError(file.string() + ": cannot open the drive file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_drive_config(ss.str(), file.string(), profile);
}

std::filesystem::path default_drive_file(const MachineProfile& profile) {
  return config_dir() / "drives" / (profile.name + ".toml");
}

}  // namespace telemill::machine_site
