#pragma once
// The simulated operator: a physical stand-in for a person holding a haptic
// device, good enough to close the haptic loop.
//
//   device: a point mass m with Coulomb + viscous friction, the grip's weight,
//           hard stops at the device workspace, and a motor whose force is
//           held between writes (zero-order hold, as in a real device);
//   hand:   a spring-damper (k_h, b_h) pulling the grip toward a scripted
//           target, with the hand's own force limit.
//
// The dynamics are integrated in fixed sub-steps (semi-implicit Euler) from
// one read() to the next, so results depend only on the read times: on the
// simulated clock a run is exactly reproducible. It also keeps an energy
// audit (hand work, friction loss) for the stability tests. Values and their
// sources: docs/operator_station.md.

#include <cstdint>

#include "telemill/core/profile.hpp"
#include "telemill/operator_station/device.hpp"
#include "telemill/operator_station/trajectory.hpp"

namespace telemill {

struct HandParams {
  double stiffness_n_per_m{300.0};  // relaxed grip / arm end-point stiffness (a few hundred N/m)
  double damping_n_s_per_m{5.0};    // arm end-point damping (a few N s/m)
  double max_force_n{30.0};         // a firm push; well above any desktop device's limit
  // Physiological tremor added to the target: 8-12 Hz, tenths of a mm at
  // the fingertip for a relaxed hand; two incommensurate components so the
  // sum does not repeat.
  double tremor_amplitude_mm{0.1};
  double tremor_hz{9.3};
};

struct DeviceDynamicsParams {
  double mass_kg{0.15};             // device end-point mass plus the fingers' share
  double coulomb_friction_n{0.05};  // back-drive friction of a desktop device
  double coulomb_v_eps_mm_s{1.0};   // friction regularization speed (avoids stick-slip chatter)
  double viscous_n_s_per_m{0.5};    // bearing/transmission viscous loss
  double substep_s{1e-4};           // integration step (10 per 1 kHz period)
  // Encoder resolution of the reported position (Phantom-class devices
  // resolve a few hundredths of a mm); 0 reports the exact position.
  double position_resolution_mm{0.02};
  bool hard_stops{true};  // stop the grip at the device workspace box
};

struct EnergyAudit {
  double hand_work_j{0.0};      // work done by the hand on the grip
  double motor_work_j{0.0};     // work done by the device's motors on the grip
  double friction_loss_j{0.0};  // energy taken out by friction and hard stops
  double kinetic_j{0.0};        // current kinetic energy
};

class SimulatedOperatorDevice final : public HapticDevice {
 public:
  // The grip starts at rest at the trajectory's first point. Throws
  // std::invalid_argument naming the bad parameter.
  SimulatedOperatorDevice(const Clock& clock, const DeviceProfile& device, HandTrajectory hand_path,
                          HandParams hand = {}, DeviceDynamicsParams dyn = {}, DeviceTiming timing = {});

  std::string describe() const override;
  const EnergyAudit& audit() const noexcept { return audit_; }
  const HandTrajectory& hand_path() const noexcept { return path_; }
  const HandParams& hand() const noexcept { return hand_; }
  const DeviceDynamicsParams& dynamics() const noexcept { return dyn_; }
  // Time since the first read, seconds (the hand script's clock).
  double script_time_s() const noexcept { return script_t_s_; }

 protected:
  Status backend_read(MonoTime now, DeviceSample& out) noexcept override;
  Status backend_write(const HapticForce& f_H, MonoTime now) noexcept override;

 private:
  void integrate_to(double t_s) noexcept;

  DeviceProfile profile_;
  HandTrajectory path_;
  HandParams hand_;
  DeviceDynamicsParams dyn_;
  Eigen::Vector3d x_m_{Eigen::Vector3d::Zero()};  // SI inside: metres
  Eigen::Vector3d v_m_s_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d f_motor_n_{Eigen::Vector3d::Zero()};
  bool started_{false};
  MonoTime t0_{};
  double script_t_s_{0.0};
  EnergyAudit audit_{};
};

}  // namespace telemill
