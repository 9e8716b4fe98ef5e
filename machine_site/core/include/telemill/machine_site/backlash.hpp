#pragma once
// Backlash compensation on direction reversal, per axis.
//
// The motor is commanded to  m = c + o,  where c is the path position and o
// an offset that sits at +b/2 while the axis last moved in + and at -b/2
// after it last moved in -. On a reversal the offset slews across the gap b
// with its own trapezoidal profile, bounded by fractions of the axis speed and
// acceleration limits (LinuxCNC bounds its backlash filter at half the joint
// limits, on top of the planned motion; grblHAL instead inserts a separate
// rapid move planned within the axis limits). The drive therefore needs
// headroom of (1 + fraction) over the profile limits; the simulated drive
// files document theirs.
//
// A reversal is recognised when the path moves against the current direction
// by more than a dead band (half a step), so sub-step dithering at rest does
// not flip the compensation back and forth.

#include <array>

namespace telemill::machine_site {

class BacklashCompensator {
 public:
  struct Axis {
    double backlash_mm{0.0};
    double speed_mm_s{0.0};
    double accel_mm_s2{0.0};
    double deadband_mm{0.0};
  };

  BacklashCompensator() = default;
  BacklashCompensator(const std::array<Axis, 3>& axes, bool enabled);

  // After homing: the reference is approached moving in +, so the nut
  // bears on its + side (the convention grblHAL also uses for its initial
  // direction). Offsets jump to their rest value; nothing is moving.
  void reset(const std::array<double, 3>& c_mm) noexcept;

  // One servo period of dt seconds with the path at c; returns the offsets.
  const std::array<double, 3>& update(const std::array<double, 3>& c_mm, double dt_s) noexcept;

  const std::array<double, 3>& offset_mm() const noexcept { return offset_; }
  // How fast each offset is slewing, mm/s (0 outside a take-up).
  const std::array<double, 3>& offset_speed_mm_s() const noexcept { return vel_; }
  bool enabled() const noexcept { return enabled_; }
  // True while an offset is still slewing (take-up in progress).
  bool slewing(int axis) const noexcept;

 private:
  std::array<Axis, 3> ax_{};
  bool enabled_{false};
  std::array<int, 3> dir_{{1, 1, 1}};
  std::array<double, 3> extreme_mm_{};  // furthest point reached in the current direction
  std::array<double, 3> offset_{};
  std::array<double, 3> vel_{};
};

}  // namespace telemill::machine_site
