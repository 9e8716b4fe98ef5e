#include "preflight.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "telemill/core/analytic_stencil.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/mesh/scene_file.hpp"
#include "telemill/operator_station/config.hpp"
#include "telemill/operator_station/tasks.hpp"

namespace fs = std::filesystem;

namespace telemill::demo {

void check_writable(const std::string& file, const char* flag) {
  const std::string what = std::string(flag) + " " + file + ": ";
  std::error_code ec;
  const fs::path p(file);
  if (file.empty()) throw std::invalid_argument(std::string(flag) + ": needs a file name");
  if (fs::is_directory(p, ec)) throw std::invalid_argument(what + "is a directory; give a file name");
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) {
    throw std::invalid_argument(what + "cannot be written: directory " + dir.string() + " does not exist");
  }
  const bool ok = fs::exists(p, ec) ? ::access(p.c_str(), W_OK) == 0 : ::access(dir.c_str(), W_OK | X_OK) == 0;
  if (!ok) throw std::invalid_argument(what + "cannot be written: " + std::strerror(errno));
}

namespace {
// "analysis_rate_hz: 5000: must be ..." -> "--analysis-rate-hz: 5000: must be ..."
std::string as_option(const std::string& message, const std::string& key, const std::string& option) {
  const std::string prefix = key + ": ";
  return option + ": " + (message.rfind(prefix, 0) == 0 ? message.substr(prefix.size()) : message);
}
}  // namespace

void check_station_choices(const StationChoices& c) {
  StationConfig cfg;
  try {
    cfg.machine = machine_profile_by_name(c.profile);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("--profile: ") + e.what());
  }
  try {
    cfg.device = device_profile_by_name(c.device);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("--device: ") + e.what());
  }
  // The haptic rate alone first, so that each error names its own option.
  cfg.haptic_rate_hz = c.haptic_rate_hz;
  try {
    cfg.validate();
  } catch (const std::exception& e) {
    throw std::invalid_argument(as_option(e.what(), "haptic_rate_hz", "--haptic-rate-hz"));
  }
  cfg.analysis_rate_hz = c.analysis_rate_hz;
  try {
    cfg.validate();
  } catch (const std::exception& e) {
    throw std::invalid_argument(as_option(e.what(), "analysis_rate_hz", "--analysis-rate-hz"));
  }
  const FlatBumpModel model = flat_bump_model_from_string(c.flat_model);
  if (model == FlatBumpModel::exact) return;
  const std::string scene = c.scene.empty() ? default_scene_for_task(c.task) : c.scene;
  if (is_scene_file(scene)) {
    throw std::invalid_argument("--flat-model " + c.flat_model +
                                ": applies to the analytic bump (bump-flat), not to the scene file " + scene);
  }
  check_flat_bump_model(model, analytic_scene_info(scene, cfg.machine));
}

std::string last_error(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line)) {
    const std::size_t at = line.find("[error] ");
    if (at != std::string::npos) last = line.substr(at + 8);
  }
  return last;
}

}  // namespace telemill::demo
