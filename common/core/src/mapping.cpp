#include "telemill/core/mapping.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace telemill {

HapticMachineMap::HapticMachineMap(double scale, MachineVec clutch_offset_M)
    : scale_(scale), offset_M_(clutch_offset_M) {
  if (!std::isfinite(scale) || scale <= 0.0) {
    throw std::invalid_argument("haptic-to-machine scale must be finite and > 0, got " + std::to_string(scale));
  }
  if (!clutch_offset_M.all_finite()) {
    throw std::invalid_argument("clutch offset must be finite");
  }
}

bool HapticMachineMap::set_scale(double scale, const HapticPoint& p_H) {
  if (!std::isfinite(scale) || scale <= 0.0 || !p_H.all_finite()) return false;
  const MachinePoint keep_M = to_machine(p_H);
  scale_ = scale;
  anchor(p_H, keep_M);
  return true;
}

}  // namespace telemill
