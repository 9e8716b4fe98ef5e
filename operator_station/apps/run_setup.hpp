#pragma once
// Everything one station run needs, from names to a ready OperatorStationApp:
// profiles, scene, scripted task, device backend, and (standalone) the
// in-process loopback mill. Shared by the operator_station binary, the tests
// and the benchmark so that they all run the same thing.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "telemill/core/analytic_stencil.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/operator_station/app.hpp"
#include "telemill/operator_station/loopback_mill.hpp"
#include "telemill/operator_station/sim_operator.hpp"
#include "telemill/operator_station/tasks.hpp"

namespace telemill {

struct RunSpec {
  std::string machine{"sherline-2001"};
  std::string device{"suzuki-2001"};
  std::string backend{"sim"};       // sim | replay | sdk
  std::string replay_file;          // backend replay
  std::string sdk_name{"default"};  // backend sdk
  std::string task{"trace-bump"};
  std::string scene;  // empty: the task's own scene; an analytic scene name, or a scene file / bare STL
  ContactModel contact{ContactModel::sliding};
  // A flat end mill on the analytic bump: the exact obstacle, or the thesis's
  // approximation (Appendix B.2) for comparison.
  FlatBumpModel flat_model{FlatBumpModel::exact};
  double duration_s{0.0};  // 0: the task's length
  std::uint64_t seed{1};
  double haptic_rate_hz{1000.0};
  double analysis_rate_hz{0.0};  // 0: the machine profile's
  double scale{0.0};             // 0: the machine profile's
  double stiffness_n_per_m{-1.0};
  double damping_n_s_per_m{-1.0};
  bool lockstep{true};
  bool realtime_priority{true};
  std::filesystem::path record_dir;
  std::uint32_t machine_id{1};
  std::uint32_t loopback_delay_periods{3};
  HandParams hand{};
  DeviceDynamicsParams dynamics{};
  DeviceTiming timing{};
  // Optional decorator around the simulated device (fault injection in
  // tests, signal filters): receives the built device, returns the one used.
  std::function<std::unique_ptr<HapticDevice>(const Clock&, std::unique_ptr<SimulatedOperatorDevice>)> wrap_sim;
  // Lock-step only: how often the loopback mill reports status on its own
  // (a real machine reports periodically, not only on receipt).
  double loopback_status_hz{10.0};
  // The link (DDS, or an in-process simulated link): when set, setpoints and
  // machine commands go there instead of the loopback mill, and the loopback
  // neither reports status nor is attached to the inbox.
  // Hold the virtual tool until the machine reports, then start there (a
  // station restarted while the machine kept its position).
  bool anchor_on_first_status{false};
  SetpointSink* external_setpoints{nullptr};
  CommandSink* external_commands{nullptr};
};

// Forwards every setpoint to the loopback mill and, if set, to an observer.
class TeeSetpointSink final : public SetpointSink {
 public:
  TeeSetpointSink(SetpointSink& a, SetpointSink* b) : a_(a), b_(b) {}
  void send_setpoint(const Setpoint& sp) noexcept override {
    a_.send_setpoint(sp);
    if (b_ != nullptr) b_->send_setpoint(sp);
  }

 private:
  SetpointSink& a_;
  SetpointSink* b_;
};

struct StationRun {
  RunSpec spec;
  MachineProfile machine;
  DeviceProfile device;
  AnalyticSceneInfo scene;  // for a mesh scene: its name, tool and plane only
  std::shared_ptr<const Stencil> stencil;
  TaskScene task_scene;  // what the task was laid out on (refers to *stencil)
  TaskScript task;
  double duration_s{0.0};
  bool path_fits_workspace{true};
  std::unique_ptr<LoopbackMill> mill;  // standalone machine; unused when the link is external
  std::unique_ptr<TeeSetpointSink> tee;
  std::unique_ptr<OperatorStationApp> app;
  SimulatedOperatorDevice* sim{nullptr};  // set for the sim backend

  // Runs the whole duration (lock-step or real time) and finishes the recording.
  void run();
  std::string meta_json() const;
};

// Throws with a clear message (unknown name, bad file, impossible config).
// `observer`, if given, also receives every setpoint.
std::unique_ptr<StationRun> make_run(const RunSpec& spec, SetpointSink* observer = nullptr);

}  // namespace telemill
