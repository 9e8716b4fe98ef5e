// Loading and validating machine and device profiles from TOML.
//
// Every check runs once, at set-up. A defect throws ProfileError with the
// message "<file>: <key>: <problem>", so the operator can find and fix it.
// Unknown keys are errors too: a misspelt key would otherwise silently leave
// a default in force.

#include "telemill/core/profile.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string_view>

namespace telemill {

Eigen::Vector3d MachineProfile::max_speed_mm_s() const {
  return {axis[0].max_speed_mm_s, axis[1].max_speed_mm_s, axis[2].max_speed_mm_s};
}
Eigen::Vector3d MachineProfile::max_accel_mm_s2() const {
  return {axis[0].max_accel_mm_s2, axis[1].max_accel_mm_s2, axis[2].max_accel_mm_s2};
}
MachinePoint MachineProfile::envelope_min_M() const {
  return {axis[0].min_mm, axis[1].min_mm, axis[2].min_mm};
}
MachinePoint MachineProfile::envelope_max_M() const {
  return {axis[0].max_mm, axis[1].max_mm, axis[2].max_mm};
}
bool MachineProfile::inside_envelope(const MachinePoint& p_M, double tol_mm) const {
  for (int i = 0; i < 3; ++i) {
    const auto& a = axis[static_cast<std::size_t>(i)];
    if (!(p_M[i] >= a.min_mm - tol_mm && p_M[i] <= a.max_mm + tol_mm)) return false;
  }
  return true;
}

namespace {

// Collects the context of one file so every message is formed the same way.
class Reader {
 public:
  Reader(const toml::table& root, std::string source) : root_(root), source_(std::move(source)) {}

  [[noreturn]] void fail(std::string_view key, const std::string& problem) const {
    throw ProfileError(source_ + ": " + std::string(key) + ": " + problem);
  }

  // Rejects keys of `table` (at dotted `prefix`) that are not in `allowed`.
  void only_keys(const toml::table& table, std::string_view prefix,
                 std::initializer_list<std::string_view> allowed) const {
    for (const auto& [k, node] : table) {
      (void)node;
      bool known = false;
      for (auto a : allowed) known = known || (k.str() == a);
      if (!known) fail(join(prefix, k.str()), "unknown key");
    }
  }

  const toml::table& table(const toml::table& parent, std::string_view prefix, std::string_view key) const {
    const toml::node* n = parent.get(key);
    if (n == nullptr) fail(join(prefix, key), "missing (a table is required)");
    const toml::table* t = n->as_table();
    if (t == nullptr) fail(join(prefix, key), "must be a table");
    return *t;
  }

  double number(const toml::table& parent, std::string_view prefix, std::string_view key) const {
    const std::string full = join(prefix, key);
    const toml::node* n = parent.get(key);
    if (n == nullptr) fail(full, "missing (a number is required)");
    double v = 0.0;
    if (const auto* f = n->as_floating_point()) {
      v = f->get();
    } else if (const auto* i = n->as_integer()) {
      v = static_cast<double>(i->get());
    } else {
      fail(full, "must be a number");
    }
    if (!std::isfinite(v)) fail(full, "must be finite, got " + format(v));
    return v;
  }

  std::string string(const toml::table& parent, std::string_view prefix, std::string_view key, bool required) const {
    const toml::node* n = parent.get(key);
    if (n == nullptr) {
      if (required) fail(join(prefix, key), "missing (a string is required)");
      return {};
    }
    const auto* s = n->as_string();
    if (s == nullptr) fail(join(prefix, key), "must be a string");
    return s->get();
  }

  static std::string join(std::string_view prefix, std::string_view key) {
    if (prefix.empty()) return std::string(key);
    return std::string(prefix) + "." + std::string(key);
  }
  static std::string format(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }

  const toml::table& root() const { return root_; }

 private:
  const toml::table& root_;
  std::string source_;
};

toml::table parse_or_throw(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, std::string_view(source));
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw ProfileError(source + ": (syntax, line " + std::to_string(b.line) + " column " + std::to_string(b.column) +
                       "): " + std::string(e.description()));
  }
}

void require(const Reader& r, bool ok, std::string_view key, const std::string& problem) {
  if (!ok) r.fail(key, problem);
}

// Limits a sane profile stays within; far outside them a number is a typo
// (a speed in mm/min, a rate in kHz) rather than a machine.
constexpr double kMaxSpeed_mm_s = 10'000.0;
constexpr double kMaxAccel_mm_s2 = 1'000'000.0;
constexpr double kMaxStepsPerMm = 1'000'000.0;
constexpr double kMaxBacklash_mm = 10.0;
constexpr double kMaxUpdateRate_hz = 10'000.0;
constexpr double kMaxScale = 1'000.0;
constexpr double kMaxTravel_mm = 100'000.0;

AxisProfile read_axis(const Reader& r, const toml::table& axes, std::string_view name) {
  const std::string prefix = "axis." + std::string(name);
  const toml::table& t = r.table(axes, "axis", name);
  r.only_keys(t, prefix,
              {"min_mm", "max_mm", "travel_mm", "max_speed_mm_s", "max_accel_mm_s2", "steps_per_mm", "backlash_mm"});
  AxisProfile a;
  a.min_mm = r.number(t, prefix, "min_mm");
  a.max_mm = r.number(t, prefix, "max_mm");
  a.travel_mm = r.number(t, prefix, "travel_mm");
  a.max_speed_mm_s = r.number(t, prefix, "max_speed_mm_s");
  a.max_accel_mm_s2 = r.number(t, prefix, "max_accel_mm_s2");
  a.steps_per_mm = r.number(t, prefix, "steps_per_mm");
  a.backlash_mm = r.number(t, prefix, "backlash_mm");
  const auto fmt = Reader::format;
  require(r, a.min_mm < a.max_mm, prefix + ".max_mm",
          "must be greater than min_mm (" + fmt(a.min_mm) + "), got " + fmt(a.max_mm));
  require(r, a.travel_mm > 0.0 && a.travel_mm <= kMaxTravel_mm, prefix + ".travel_mm",
          "must be in (0, " + fmt(kMaxTravel_mm) + "], got " + fmt(a.travel_mm));
  require(r, a.max_mm - a.min_mm <= a.travel_mm, prefix + ".travel_mm",
          "envelope max_mm - min_mm (" + fmt(a.max_mm - a.min_mm) + ") exceeds the travel " + fmt(a.travel_mm));
  require(r, a.max_speed_mm_s > 0.0 && a.max_speed_mm_s <= kMaxSpeed_mm_s, prefix + ".max_speed_mm_s",
          "must be in (0, " + fmt(kMaxSpeed_mm_s) + "], got " + fmt(a.max_speed_mm_s));
  require(r, a.max_accel_mm_s2 > 0.0 && a.max_accel_mm_s2 <= kMaxAccel_mm_s2, prefix + ".max_accel_mm_s2",
          "must be in (0, " + fmt(kMaxAccel_mm_s2) + "], got " + fmt(a.max_accel_mm_s2));
  require(r, a.steps_per_mm > 0.0 && a.steps_per_mm <= kMaxStepsPerMm, prefix + ".steps_per_mm",
          "must be in (0, " + fmt(kMaxStepsPerMm) + "], got " + fmt(a.steps_per_mm));
  require(r, a.backlash_mm >= 0.0 && a.backlash_mm <= kMaxBacklash_mm, prefix + ".backlash_mm",
          "must be in [0, " + fmt(kMaxBacklash_mm) + "], got " + fmt(a.backlash_mm));
  return a;
}

std::string read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ProfileError(file.string() + ": (file): cannot be opened");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::filesystem::path named_file(const std::string& kind, const std::string& name) {
  // A name is a file stem, never a path: "../x" must not reach outside config/.
  const bool ok = !name.empty() && name.find_first_of("/\\") == std::string::npos && name != "." && name != "..";
  if (!ok) throw ProfileError(kind + " profile name '" + name + "': not a plain name");
  return config_dir() / kind / (name + ".toml");
}

}  // namespace

MachineProfile parse_machine_profile(std::string_view toml_text, const std::string& source_name) {
  const toml::table root = parse_or_throw(toml_text, source_name);
  const Reader r(root, source_name);
  r.only_keys(root, "", {"name", "description", "update_rate_hz", "haptic_scale", "spindle_max_rpm", "axis"});
  MachineProfile p;
  p.name = r.string(root, "", "name", true);
  require(r, !p.name.empty(), "name", "must not be empty");
  p.description = r.string(root, "", "description", false);
  p.update_rate_hz = r.number(root, "", "update_rate_hz");
  p.haptic_scale = r.number(root, "", "haptic_scale");
  p.spindle_max_rpm = r.number(root, "", "spindle_max_rpm");
  const auto fmt = Reader::format;
  require(r, p.update_rate_hz > 0.0 && p.update_rate_hz <= kMaxUpdateRate_hz, "update_rate_hz",
          "must be in (0, " + fmt(kMaxUpdateRate_hz) + "], got " + fmt(p.update_rate_hz));
  require(r, p.haptic_scale > 0.0 && p.haptic_scale <= kMaxScale, "haptic_scale",
          "must be in (0, " + fmt(kMaxScale) + "], got " + fmt(p.haptic_scale));
  require(r, p.spindle_max_rpm >= 0.0 && p.spindle_max_rpm <= 200'000.0, "spindle_max_rpm",
          "must be in [0, 200000], got " + fmt(p.spindle_max_rpm));
  const toml::table& axes = r.table(root, "", "axis");
  r.only_keys(axes, "axis", {"x", "y", "z"});
  p.axis[0] = read_axis(r, axes, "x");
  p.axis[1] = read_axis(r, axes, "y");
  p.axis[2] = read_axis(r, axes, "z");
  return p;
}

DeviceProfile parse_device_profile(std::string_view toml_text, const std::string& source_name) {
  const toml::table root = parse_or_throw(toml_text, source_name);
  const Reader r(root, source_name);
  r.only_keys(root, "",
              {"name", "description", "max_force_n", "max_stiffness_n_per_m", "max_damping_n_s_per_m", "workspace_mm",
               "grip_weight_n"});
  DeviceProfile d;
  d.name = r.string(root, "", "name", true);
  require(r, !d.name.empty(), "name", "must not be empty");
  d.description = r.string(root, "", "description", false);
  d.max_force_n = r.number(root, "", "max_force_n");
  d.max_stiffness_n_per_m = r.number(root, "", "max_stiffness_n_per_m");
  d.max_damping_n_s_per_m = r.number(root, "", "max_damping_n_s_per_m");
  d.grip_weight_n = r.number(root, "", "grip_weight_n");
  const auto fmt = Reader::format;
  require(r, d.max_force_n > 0.0 && d.max_force_n <= 1000.0, "max_force_n",
          "must be in (0, 1000], got " + fmt(d.max_force_n));
  require(r, d.max_stiffness_n_per_m > 0.0 && d.max_stiffness_n_per_m <= 1e6, "max_stiffness_n_per_m",
          "must be in (0, 1e6], got " + fmt(d.max_stiffness_n_per_m));
  require(r, d.max_damping_n_s_per_m >= 0.0 && d.max_damping_n_s_per_m <= 1e4, "max_damping_n_s_per_m",
          "must be in [0, 1e4], got " + fmt(d.max_damping_n_s_per_m));
  require(r, d.grip_weight_n >= 0.0 && d.grip_weight_n < d.max_force_n, "grip_weight_n",
          "must be in [0, max_force_n), got " + fmt(d.grip_weight_n));
  const toml::node* ws = root.get("workspace_mm");
  if (ws == nullptr) r.fail("workspace_mm", "missing (an array of 3 numbers is required)");
  const toml::array* arr = ws->as_array();
  if (arr == nullptr || arr->size() != 3) r.fail("workspace_mm", "must be an array of 3 numbers [x, y, z]");
  for (std::size_t i = 0; i < 3; ++i) {
    const toml::node* e = arr->get(i);
    double v = 0.0;
    if (e == nullptr) {
      r.fail("workspace_mm", "element " + std::to_string(i) + " is missing");
    } else if (const auto* f = e->as_floating_point()) {
      v = f->get();
    } else if (const auto* n = e->as_integer()) {
      v = static_cast<double>(n->get());
    } else {
      r.fail("workspace_mm", "element " + std::to_string(i) + " must be a number");
    }
    if (!(std::isfinite(v) && v > 0.0 && v <= 10'000.0)) {
      r.fail("workspace_mm", "element " + std::to_string(i) + " must be in (0, 10000] mm, got " + fmt(v));
    }
    d.workspace_mm[static_cast<Eigen::Index>(i)] = v;
  }
  return d;
}

MachineProfile load_machine_profile(const std::filesystem::path& file) {
  return parse_machine_profile(read_file(file), file.string());
}

DeviceProfile load_device_profile(const std::filesystem::path& file) {
  return parse_device_profile(read_file(file), file.string());
}

std::filesystem::path config_dir() {
  if (const char* env = std::getenv("TELEMILL_CONFIG_DIR"); env != nullptr && *env != '\0') {
    return std::filesystem::path(env);
  }
  return std::filesystem::path(TELEMILL_DEFAULT_CONFIG_DIR);
}

MachineProfile machine_profile_by_name(const std::string& name) {
  return load_machine_profile(named_file("machines", name));
}

DeviceProfile device_profile_by_name(const std::string& name) {
  return load_device_profile(named_file("devices", name));
}

}  // namespace telemill
