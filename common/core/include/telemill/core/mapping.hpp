#pragma once
// The map between haptic space and machine space:
//
//   p_M = p_H / scale + clutch_offset_M
//
// `scale` is haptic millimetres per machine millimetre (10 in the thesis: the
// operator's hand moves ten times as far as the cutter). The clutch offset lets
// the operator re-home the device while the tool stays put, like lifting a
// mouse: while the clutch is held the offset follows the grip so the mapped
// point does not move.

#include "telemill/core/frames.hpp"

namespace telemill {

class HapticMachineMap {
 public:
  HapticMachineMap() = default;
  // Throws std::invalid_argument when scale is not finite and positive.
  explicit HapticMachineMap(double scale, MachineVec clutch_offset_M = {});

  double scale() const { return scale_; }
  const MachineVec& clutch_offset_M() const { return offset_M_; }

  MachinePoint to_machine(const HapticPoint& p_H) const {
    return MachinePoint(Eigen::Vector3d(p_H.v / scale_ + offset_M_.v));
  }
  HapticPoint to_haptic(const MachinePoint& p_M) const {
    return HapticPoint(Eigen::Vector3d((p_M.v - offset_M_.v) * scale_));
  }
  MachineVec to_machine(const HapticVec& d_H) const { return MachineVec(Eigen::Vector3d(d_H.v / scale_)); }
  HapticVec to_haptic(const MachineVec& d_M) const { return HapticVec(Eigen::Vector3d(d_M.v * scale_)); }

  // Re-anchors so that the grip at p_H maps onto p_M (clutch release, or
  // re-anchoring to the machine's reported position after a link loss).
  void anchor(const HapticPoint& p_H, const MachinePoint& p_M) {
    offset_M_ = MachineVec(Eigen::Vector3d(p_M.v - p_H.v / scale_));
  }
  // Changes the scale keeping the machine point under p_H fixed.
  // Returns false (and changes nothing) when scale is not finite and positive.
  bool set_scale(double scale, const HapticPoint& p_H);

 private:
  double scale_{1.0};
  MachineVec offset_M_{};
};

}  // namespace telemill
