#pragma once
// Replay of a recorded device trajectory.
//
// The file is CSV with a header row. Required columns, in any order:
//   t_s, p_H_x_mm, p_H_y_mm, p_H_z_mm
// (so a recording's haptic.csv replays as it is; other columns are ignored).
// Rules, each checked with the file name and line number in the error:
// every row has as many fields as the header; every required field is a
// finite number; times strictly increase; at least two rows.

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "telemill/operator_station/device.hpp"
#include "telemill/operator_station/trajectory.hpp"

namespace telemill {

class ReplayError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses the text; throws ReplayError("<source>:<line>: <what>").
std::vector<TimedPoint> parse_replay(std::string_view text, const std::string& source_name);
std::vector<TimedPoint> load_replay(const std::filesystem::path& file);

// Plays the trajectory against the station clock from the first read: the
// grip follows the recording exactly (the device is treated as position
// driven), forces are accepted and ignored. After the last row the grip
// stays at the last point.
class ReplayDevice final : public HapticDevice {
 public:
  ReplayDevice(const Clock& clock, double max_force_n, std::vector<TimedPoint> knots, std::string source_name,
               DeviceTiming timing = {});
  std::string describe() const override;
  double duration_s() const noexcept { return path_.duration_s(); }

 protected:
  Status backend_read(MonoTime now, DeviceSample& out) noexcept override;
  Status backend_write(const HapticForce& f_H, MonoTime now) noexcept override;

 private:
  HandTrajectory path_;
  std::string source_;
  double t_offset_s_{0.0};  // recording time of the first knot
  bool started_{false};
  MonoTime t0_{};
};

}  // namespace telemill
