#pragma once
// The way back to the path after a servo stall.
//
// Between servo cycles the step generator runs to the last target and then
// keeps its rate (drive.hpp). When the host stalls the servo thread for more
// than a period, the generator goes on at that rate while the path turns:
// at the next cycle it is off the path by up to the path's change of speed
// times the stall (a 30 ms stall across one 30 Hz knot of the Sherline:
// 0.47 mm/s x 30 ms = 14 um, 9 microsteps). Commanding the path target then
// asks for that distance in one servo period, a jump of speed of 14 mm/s
// that pulls the motor out of step. Instead the core takes the generator's
// position and rate as they are, holds the difference to the path as an
// offset q moving at q' (so the target continues the generator's motion),
// and slews q to zero within its own speed and acceleration bounds, as
// the backlash take-up does. Between stalls q = 0 and the targets are the
// path's exactly.

#include <array>

#include "telemill/machine_site/drive.hpp"

namespace telemill::machine_site {

class StallCatchUp {
 public:
  struct Axis {
    double speed_mm_s{0.0};   // |q'| bound
    double accel_mm_s2{0.0};  // |q''| bound
  };

  StallCatchUp() = default;
  explicit StallCatchUp(const std::array<Axis, 3>& axes) : ax_(axes) {}

  // No offset (homing, output off, e-stop).
  void reset() noexcept;

  // A late cycle: the generator is at fb's generator_mm moving at
  // generator_rate_mm_s; the path wants target_mm at the end of the coming
  // period of dt, moving at path_rate_mm_s. Sets q so the target continues
  // the generator's motion for that period.
  void resync(const std::array<double, 3>& target_mm, const std::array<double, 3>& path_rate_mm_s,
              const DriveFeedback& fb, double dt_s) noexcept;
  // An on-time cycle: q moves one period toward zero.
  void update(double dt_s) noexcept;

  const std::array<double, 3>& offset_mm() const noexcept { return q_; }
  bool active() const noexcept;

 private:
  std::array<Axis, 3> ax_{};
  std::array<double, 3> q_{};
  std::array<double, 3> qv_{};
};

}  // namespace telemill::machine_site
