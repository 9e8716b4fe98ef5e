#pragma once
// A trivial in-process machine so the station runs standalone: it plays each
// setpoint back after a fixed number of periods (a stand-in for the playout
// latency) and reports that position as its status, synchronously, to the
// station's inbox. It also checks the proxy contract's per-axis speed bound
// and counts violations. The real machine site replaces it.

#include <array>
#include <cstdint>

#include "telemill/core/ports.hpp"
#include "telemill/core/profile.hpp"

namespace telemill {

class LoopbackMill final : public SetpointSink, public CommandSink {
 public:
  // delay_periods in [0, 63].
  LoopbackMill(const MachineProfile& machine, std::uint32_t delay_periods = 3);

  void attach(StationInbox* inbox, const Clock* clock) noexcept {
    inbox_ = inbox;
    clock_ = clock;
  }
  void send_setpoint(const Setpoint& sp) noexcept override;
  void send_command(const Command& cmd) noexcept override;
  // Reports the current status to the inbox (periodic status, as a machine
  // sends it whether or not setpoints arrive). Two periodic reports with no
  // setpoint between them mean the stream ran dry: the mill has played out
  // what it had and holds at rest at the last setpoint, as a machine does.
  void publish_status() noexcept;

  std::uint64_t received() const noexcept { return status_.counters.received; }
  std::uint64_t speed_violations() const noexcept { return speed_violations_; }
  std::uint64_t commands() const noexcept { return commands_; }
  const MachineStatus& status() const noexcept { return status_; }

 private:
  Eigen::Vector3d v_max_mm_s_;
  std::uint32_t delay_;
  std::array<MachinePoint, 64> ring_{};
  std::uint64_t n_{0};
  std::uint64_t session_{0};
  bool have_prev_{false};
  Setpoint prev_{};
  std::uint64_t speed_violations_{0};
  std::uint64_t commands_{0};
  MachineStatus status_{};
  std::uint32_t quiet_reports_{0};
  void report() noexcept;
  StationInbox* inbox_{nullptr};
  const Clock* clock_{nullptr};
};

}  // namespace telemill
