#pragma once
// The operator station as one object: device, haptic loop, analysis loop,
// recorder. The seam to the rest of the system:
//   - setpoints go to a SetpointSink, machine commands to a CommandSink
//     (the DDS publisher, or LoopbackMill standalone, or a test);
//   - machine status, acks and peer liveliness come in through inbox();
//   - run_for() runs the loops on real-time threads on the steady clock;
//     step_to() runs them in deterministic lock-step on a simulated clock,
//     on the calling thread (other lock-step components, e.g. an in-process
//     machine site, add their periodic tasks to scheduler()).
//
// Threading: construct, command and query from one control thread. Inbox
// calls may come from one transport thread.

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "telemill/core/analysis.hpp"
#include "telemill/core/coupling.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/operator_station/analysis_loop.hpp"
#include "telemill/operator_station/config.hpp"
#include "telemill/operator_station/device.hpp"
#include "telemill/operator_station/haptic_loop.hpp"
#include "telemill/operator_station/lockstep.hpp"
#include "telemill/operator_station/realtime.hpp"
#include "telemill/operator_station/recorder.hpp"

namespace telemill {

enum class TimingMode { realtime, lockstep };

using DeviceFactory = std::function<std::unique_ptr<HapticDevice>(const Clock& clock)>;

class OperatorStationApp final : public StationInbox {
 public:
  // Validates the config, builds the device through the factory (on the
  // app's clock), reads it once to anchor the map so that the grip maps onto
  // start_M, and sets up the loops. Throws (ConfigError, std::runtime_error)
  // with a message naming what is wrong; nothing has moved then.
  OperatorStationApp(StationConfig config, std::shared_ptr<const Stencil> stencil, const MachinePoint& start_M,
                     const DeviceFactory& make_device, SetpointSink& setpoints, CommandSink& commands, TimingMode mode);
  ~OperatorStationApp() override;

  // ---- StationInbox (transport thread) ----
  void on_status(const MachineStatus& st, MonoTime rx_time) noexcept override;
  void on_ack(const CommandAck& ack, MonoTime rx_time) noexcept override;
  void on_peer_alive(bool alive, MonoTime at) noexcept override;
  StationInbox& inbox() noexcept { return *this; }

  // ---- running ----
  void run_for(double seconds);  // realtime mode only
  void step_to(MonoTime t);      // lockstep mode only
  Clock& clock() noexcept { return *clock_; }
  LockstepScheduler& scheduler();  // lockstep mode only

  // ---- operator commands (control thread) ----
  void set_clutch(bool engaged) noexcept;
  void set_scale(double scale) noexcept;
  void rearm_device() noexcept;
  void set_spindle(bool on, double rpm) noexcept;
  void set_coolant(bool on) noexcept;
  void send_machine_command(Command cmd) noexcept;

  // ---- queries ----
  const StationConfig& config() const noexcept { return cfg_; }
  const CouplingGains& gains() const noexcept { return gains_; }
  HapticDevice& device() noexcept { return *device_; }
  HapticLoop& haptic_loop() noexcept { return *haptic_; }
  AnalysisLoop& analysis_loop() noexcept { return *analysis_; }
  Recorder* recorder() noexcept { return recorder_.get(); }
  const VirtualToolModel& model() const noexcept { return *model_; }
  ToolSnapshot tool_snapshot() const noexcept { return tool_.load(); }
  GripSnapshot grip_snapshot() const noexcept { return grip_.load(); }
  bool link_alive() const noexcept { return link_.alive.load(std::memory_order_acquire); }
  // What a display shows: "LINK LOST", "MACHINE HOLD", "OPERATOR ACTION
  // NEEDED", "DEVICE FAULT", or the tool position.
  std::string display_line() const;
  // Empty, or what the machine needs an operator to do before the station
  // can drive it again.
  std::string awaiting_operator() const;
  // Lock-step timing or real-time timing of each loop (after run_for).
  const LoopTiming* haptic_timing() const noexcept { return haptic_timing_ ? &*haptic_timing_ : nullptr; }
  const LoopTiming* analysis_timing() const noexcept { return analysis_timing_ ? &*analysis_timing_ : nullptr; }
  const std::string& rt_warning() const noexcept { return rt_warning_; }
  std::uint64_t acks_received() const noexcept { return acks_.load(std::memory_order_relaxed); }
  std::uint64_t statuses_received() const noexcept { return status_count_.load(std::memory_order_relaxed); }

  // Summary of the run as JSON text; ok=false when samples were dropped or
  // the device faulted. `extra` is merged in at the top level.
  std::string summary_json(const std::string& extra_json_object = "{}") const;
  bool summary_ok(std::string* why = nullptr) const;
  // Drains the recorder and writes meta.json (lock-step: also call at the end).
  void finish_recording(const std::string& meta_json_object);

 private:
  void post(const StationCommand& c) noexcept;
  void watch_display();

  StationConfig cfg_;
  TimingMode mode_;
  std::unique_ptr<Clock> clock_;
  SimClock* sim_clock_{nullptr};
  std::shared_ptr<const Stencil> stencil_;
  std::unique_ptr<VirtualToolModel> model_;
  CouplingGains gains_{};
  std::unique_ptr<HapticDevice> device_;
  std::unique_ptr<Recorder> recorder_;
  Seqlock<ToolSnapshot> tool_;
  Seqlock<GripSnapshot> grip_;
  Seqlock<StatusSnapshot> status_;
  std::atomic<std::uint64_t> status_count_{0};  // written by the transport thread
  std::atomic<std::uint64_t> statuses_out_of_order_{0};
  std::int64_t newest_machine_time_ns_{INT64_MIN};  // transport thread only
  std::uint64_t status_order_epoch_{0};             // transport thread only
  LinkState link_;
  SpscRing<StationCommand> station_commands_{256};
  SetpointSink& setpoints_;
  CommandSink& machine_commands_;
  std::unique_ptr<HapticLoop> haptic_;
  std::unique_ptr<AnalysisLoop> analysis_;
  std::unique_ptr<LockstepScheduler> scheduler_;
  std::optional<LoopTiming> haptic_timing_;
  std::optional<LoopTiming> analysis_timing_;
  std::string rt_warning_;
  std::atomic<std::uint64_t> acks_{0};
  std::uint64_t next_command_id_{1};
  std::string last_display_;
  WaitCause was_waiting_{WaitCause::none};
  bool was_faulted_{false};
  std::int64_t haptic_prev_ns_{0};
  double haptic_rate_hz_{1000.0};  // exactly 1e9 / a whole number of ns
  double analysis_rate_hz_{30.0};
};

}  // namespace telemill
