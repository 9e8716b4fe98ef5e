#pragma once
// What the launcher checks before it starts a child, and what it reads from a
// child that stopped: bad input is named by the demo's own option, before
// the run, and a half that fails ends the demo with its own error.

#include <filesystem>
#include <string>

namespace telemill::demo {

// Throws std::invalid_argument naming `flag` when `file` could not be
// written: its directory is missing, it is a directory, or no permission.
void check_writable(const std::string& file, const char* flag);

struct StationChoices {
  std::string profile;
  std::string device;
  std::string task;
  std::string scene;  // empty: the task's own
  double haptic_rate_hz{1000.0};
  double analysis_rate_hz{0.0};  // 0: the profile's
  std::string flat_model{"exact"};
};
// Throws std::invalid_argument naming the option (--haptic-rate-hz,
// --analysis-rate-hz, --flat-model, --profile, --device) that is wrong.
void check_station_choices(const StationChoices& c);

// The last error a child logged (spdlog's "[error]" lines), without the
// time stamp and level; empty when it logged none.
std::string last_error(const std::filesystem::path& log);

}  // namespace telemill::demo
