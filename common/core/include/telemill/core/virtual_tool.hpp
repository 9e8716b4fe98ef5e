#pragma once
// The virtual tool: the operator station's model of the remote machine, and
// the only thing the machine is ever told to do. Written by the analysis loop
// alone; read by the haptic loop, the recorder and the link.

#include <cstdint>

#include "telemill/core/frames.hpp"

namespace telemill {

// Which limiter shaped this step's result. Bits, so a step can be several.
enum LimiterFlag : std::uint32_t {
  kSpeedLimited = 1u << 0,     // the per-axis velocity limit scaled the move
  kAccelLimited = 1u << 1,     // the per-axis acceleration limit changed the move
  kCollision = 1u << 2,        // the stencil stopped or redirected the move
  kEnvelopeLimited = 1u << 3,  // the machine envelope clamped the move
  kBraking = 1u << 4,          // the stopping-distance guard chose to brake
  kHeld = 1u << 5,             // the tool is frozen (input fault, link lost)
};

enum class ContactModel : std::uint8_t {
  sticking,  // a colliding target leaves the tool at its last good position
  sliding,   // the tool goes to the free position nearest the target
};

struct VirtualTool {
  MachinePoint p_M{};   // tool tip (lowest point of the cutter on its axis), mm
  MachineVec step_M{};  // displacement of the last analysis step, mm (carries velocity)
  double spindle_rpm{0.0};
  bool spindle_on{false};
  bool coolant_on{false};
  std::uint32_t flags{0};  // LimiterFlag bits of the last step

  bool has(LimiterFlag f) const { return (flags & f) != 0; }
};

}  // namespace telemill
