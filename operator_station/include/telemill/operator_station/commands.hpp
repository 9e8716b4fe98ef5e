#pragma once
// Operator commands to the station's analysis loop (clutch, scale, re-arm),
// queued through an SPSC ring from the one control thread.

#include <cstdint>

namespace telemill {

enum class StationCommandType : std::uint8_t {
  clutch,        // flag: engaged (re-home the device without moving the tool)
  set_scale,     // value: haptic mm per machine mm
  rearm_device,  // clear a latched device fault (re-anchors, so nothing jumps)
  spindle,       // flag: on, value: rpm
  coolant,       // flag: on
};

struct StationCommand {
  StationCommandType type{StationCommandType::clutch};
  bool flag{false};
  double value{0.0};
};

}  // namespace telemill
