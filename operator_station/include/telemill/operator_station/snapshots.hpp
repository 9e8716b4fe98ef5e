#pragma once
// Plain records shared between the loops (through Seqlock) and with the
// recorder (through SpscRing). Plain doubles rather than Eigen types so they
// are trivially copyable. Frames are in the names.

#include <array>
#include <cstdint>

#include "telemill/core/frames.hpp"

namespace telemill {

using Xyz = std::array<double, 3>;

inline Xyz xyz(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
inline Eigen::Vector3d vec(const Xyz& a) {
  return {a[0], a[1], a[2]};
}

// Written by the analysis loop, read by the haptic loop: the virtual tool
// and the map that puts it into haptic space.
struct ToolSnapshot {
  Xyz p_M{};               // virtual tool tip, machine mm
  Xyz step_M{};            // last analysis step, machine mm
  double period_s{0.0};    // analysis period (step_M / period_s = tool velocity)
  double scale{1.0};       // haptic mm per machine mm
  Xyz offset_M{};          // clutch offset of the map
  std::uint32_t flags{0};  // LimiterFlag bits
  bool clutch{false};      // clutch engaged: no coupling force
  bool valid{false};       // false until the analysis loop has published once
  std::uint32_t epoch{0};  // device epoch the map was anchored for (see GripSnapshot)
};

// Written by the haptic loop, read by the analysis loop.
struct GripSnapshot {
  Xyz p_H{};
  Xyz v_H{};
  std::int64_t t_ns{0};
  bool valid{false};  // false when the device read failed (the tool then holds)
  std::uint8_t device_status{0};
  bool button{false};
  // +1 at every re-arm after a device fault. The haptic loop applies force
  // only once the analysis loop has re-anchored the map for this epoch, so
  // a grip that wandered off during the fault gets no kick.
  std::uint32_t epoch{0};
};

// One haptic-loop sample, as recorded.
struct HapticRecord {
  std::int64_t t_ns{0};
  Xyz p_H{};
  Xyz v_H{};
  Xyz grip_M{};  // the grip mapped to machine space
  Xyz tool_H{};  // the virtual tool mapped to haptic space
  Xyz tool_M{};
  Xyz f_H{};
  std::uint32_t tool_flags{0};
  std::uint8_t device_status{0};
  bool saturated{false};
  bool fault{false};  // force zeroed because of a device fault
  std::int64_t wake_late_ns{0};
  std::int64_t period_ns{0};  // since the previous iteration started
  std::int64_t body_ns{0};
};

// One analysis-loop sample, as recorded.
struct AnalysisRecord {
  std::int64_t t_ns{0};
  Xyz target_M{};
  Xyz tool_M{};
  Xyz step_M{};
  std::uint32_t flags{0};
  std::uint8_t step_status{0};
  std::uint64_t session{0};
  std::uint64_t sequence{0};  // 0 when no setpoint was sent
  bool clutch{false};
  bool link_up{true};
  bool grip_valid{true};
  bool has_machine{false};  // a machine status has been received
  std::int64_t machine_rx_ns{0};
  Xyz machine_M{};  // machine's reported position (motor counts)
  std::uint8_t machine_state{0};
  double scale{1.0};
  std::int64_t body_ns{0};
};

// The latest machine status as the analysis loop needs it.
struct StatusSnapshot {
  std::uint64_t count{0};  // statuses received so far
  std::int64_t rx_ns{0};
  Xyz motor_M{};
  Xyz table_M{};
  std::uint8_t state{0};   // MachineState
  std::uint8_t reason{0};  // Reason
  bool at_rest{false};
  std::uint64_t session{0};
  std::uint64_t last_sequence{0};
  std::uint64_t seen_session{0};
  double playout_latency_s{0.0};
};

}  // namespace telemill
