#pragma once
// Shared closed-loop checks: a setpoint observer that verifies the proxy
// contract, and an energy probe for the stability measure.

#include <string>
#include <vector>

#include "run_setup.hpp"

namespace telemill::test {

// Records setpoints and checks each against the machine profile and stencil.
class ContractObserver final : public SetpointSink {
 public:
  void bind(const MachineProfile& m, const Stencil& s) {
    machine_ = &m;
    stencil_ = &s;
    sps_.reserve(1 << 16);
  }
  void send_setpoint(const Setpoint& sp) noexcept override;
  const std::vector<Setpoint>& setpoints() const { return sps_; }
  // First violation found ("" if none), with the setpoint index.
  const std::string& violation() const { return violation_; }
  std::size_t violations() const { return count_; }

 private:
  void fail(std::size_t i, const std::string& what);
  const MachineProfile* machine_{nullptr};
  const Stencil* stencil_{nullptr};
  std::vector<Setpoint> sps_;
  std::string violation_;
  std::size_t count_{0};
};

// Stability measure. Mechanical energy of the simulated device, E = kinetic
// + coupling-spring potential (with the saturated spring's potential), is
// compared with the work put in by the hand and by the moving virtual tool
// (the spring's anchor). A stable coupled system never holds more energy
// than it was given: E(t) - E(0) <= W_hand(t) + W_tool(t) + tol. A sampled
// spring that pumps energy (the classic zero-order-hold instability) breaks
// this, however slowly it grows.
class EnergyProbe {
 public:
  // Adds a 1 kHz lock-step task after the loops' own tasks.
  void attach(StationRun& run);
  double max_excess_j() const { return max_excess_j_; }  // max of E - E0 - W_hand - W_tool
  double max_energy_j() const { return max_energy_j_; }
  double hand_work_j() const { return hand_work_j_; }
  std::size_t samples() const { return n_; }

 private:
  double spring_j(const Xyz& grip_H, const Xyz& tool_H) const;
  void sample();
  StationRun* run_{nullptr};
  bool first_{true};
  double e0_{0.0};
  double w_tool_j_{0.0};
  double hand_work_j_{0.0};
  double max_excess_j_{-1e300};
  double max_energy_j_{0.0};
  Xyz last_tool_H_{};
  std::size_t n_{0};
};

Xyz tool_in_haptic(const ToolSnapshot& t);

}  // namespace telemill::test
