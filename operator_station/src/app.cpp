#include "telemill/operator_station/app.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace telemill {
namespace {

nlohmann::json timing_json(const DurationHistogram& h) {
  auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  return {{"count", h.count()},
          {"p50_us", us(h.quantile_ns(0.5))},
          {"p99_us", us(h.quantile_ns(0.99))},
          {"p999_us", us(h.quantile_ns(0.999))},
          {"max_us", us(h.max_ns())},
          {"mean_us", h.mean_ns() * 1e-3},
          {"resolution_us", us(h.bin_ns())}};
}

nlohmann::json loop_json(const LoopTiming& t) {
  return {{"iterations", t.iterations},
          {"overruns", t.overruns},
          {"wake_late", timing_json(t.wake_late)},
          {"period_error", timing_json(t.period_err)},
          {"body", timing_json(t.body)}};
}

}  // namespace

OperatorStationApp::OperatorStationApp(StationConfig config, std::shared_ptr<const Stencil> stencil,
                                       const MachinePoint& start_M, const DeviceFactory& make_device,
                                       SetpointSink& setpoints, CommandSink& commands, TimingMode mode)
    : cfg_(std::move(config)),
      mode_(mode),
      stencil_(std::move(stencil)),
      setpoints_(setpoints),
      machine_commands_(commands) {
  cfg_.validate();
  if (!stencil_) throw ConfigError("stencil: none given");
  if (mode_ == TimingMode::lockstep) {
    auto sim = std::make_unique<SimClock>(MonoTime{0});
    sim_clock_ = sim.get();
    clock_ = std::move(sim);
  } else {
    clock_ = std::make_unique<SteadyClock>();
  }
  model_ = std::make_unique<VirtualToolModel>(cfg_.machine, stencil_, cfg_.contact);
  try {
    gains_ =
        make_coupling_gains(cfg_.device, cfg_.stiffness_n_per_m, cfg_.damping_n_s_per_m, 1.0 / cfg_.haptic_rate_hz);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string("coupling gains: ") + e.what());
  }
  if (!start_M.all_finite() || !cfg_.machine.inside_envelope(start_M)) {
    std::ostringstream os;
    os << "start point (" << start_M.x() << ", " << start_M.y() << ", " << start_M.z()
       << ") mm is outside the envelope of machine '" << cfg_.machine.name << "'";
    throw ConfigError(os.str());
  }
  if (stencil_->collides(start_M)) {
    std::ostringstream os;
    os << "start point (" << start_M.x() << ", " << start_M.y() << ", " << start_M.z() << ") mm is inside the stencil ("
       << stencil_->describe() << ")";
    throw ConfigError(os.str());
  }
  if (!make_device) throw ConfigError("device: no device factory");
  device_ = make_device(*clock_);
  if (!device_) throw ConfigError("device: the factory returned no device");
  if (device_->max_force_n() > cfg_.device.max_force_n) {
    throw ConfigError("device: backend force limit " + std::to_string(device_->max_force_n()) +
                      " N exceeds the profile's " + std::to_string(cfg_.device.max_force_n) + " N");
  }
  DeviceSample s0{};
  const Status st0 = device_->read(clock_->now(), s0);
  if (st0 != Status::ok) {
    device_->zero_force(clock_->now());
    throw std::runtime_error("device " + device_->describe() +
                             ": cannot read the initial position: " + std::string(to_string(st0)));
  }
  device_->zero_force(clock_->now());
  HapticMachineMap map(cfg_.effective_scale());
  map.anchor(s0.p_H, start_M);
  VirtualTool vt0{};
  vt0.p_M = start_M;

  if (!cfg_.record_dir.empty()) {
    recorder_ = std::make_unique<Recorder>(cfg_.record_dir, cfg_.haptic_ring, cfg_.analysis_ring);
  }
  GripSnapshot g0{};
  g0.p_H = xyz(s0.p_H.v);
  g0.v_H = xyz(s0.v_H.v);
  g0.t_ns = s0.t.ns;
  g0.valid = true;
  grip_.store(g0);

  haptic_ = std::make_unique<HapticLoop>(*clock_, *device_, gains_, tool_, grip_, recorder_.get());
  AnalysisSetup setup{};
  setup.machine_id = cfg_.machine_id;
  // Periods are whole nanoseconds, and the model plans with exactly the
  // period the setpoints announce (a machine checks |dp| <= v_max T with it).
  const std::int64_t analysis_period_ns = std::llround(1e9 / cfg_.effective_analysis_rate_hz());
  const std::int64_t haptic_period_ns = std::llround(1e9 / cfg_.haptic_rate_hz);
  analysis_rate_hz_ = 1e9 / static_cast<double>(analysis_period_ns);
  haptic_rate_hz_ = 1e9 / static_cast<double>(haptic_period_ns);
  setup.period_s = static_cast<double>(analysis_period_ns) * 1e-9;
  setup.anchor_on_first_status = cfg_.anchor_on_first_status;
  // A new station run is a new stream. Lock-step runs start at 1 so that they
  // are reproducible; real-time runs take the wall clock so that a restarted
  // station never reuses a session id.
  setup.first_session = mode_ == TimingMode::lockstep
                            ? 1u
                            : static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
  analysis_ = std::make_unique<AnalysisLoop>(*clock_, *model_, setup, map, vt0, grip_, tool_, status_, link_,
                                             station_commands_, setpoints_, recorder_.get());
  if (mode_ == TimingMode::lockstep) {
    scheduler_ = std::make_unique<LockstepScheduler>(*sim_clock_);
    const MonoTime t0 = clock_->now();
    haptic_prev_ns_ = t0.ns;
    const std::int64_t nominal_ns = haptic_period_ns;
    scheduler_->add("haptic", haptic_rate_hz_, t0, [this, nominal_ns](MonoTime d) {
      const std::int64_t period = d.ns == haptic_prev_ns_ ? nominal_ns : d.ns - haptic_prev_ns_;
      haptic_prev_ns_ = d.ns;
      haptic_->step(d, 0, period);
    });
    scheduler_->add("analysis", analysis_rate_hz_, t0, [this](MonoTime d) { analysis_->step(d); });
  }
}

OperatorStationApp::~OperatorStationApp() {
  if (device_) device_->zero_force(clock_->now());
}

void OperatorStationApp::on_status(const MachineStatus& st, MonoTime rx_time) noexcept {
  // A reordering link can deliver an older status after a newer one; the
  // loop must never act on the older. The machine's own clock orders them
  // (no clock agreement needed); a restarted machine (the link reports a
  // loss first) starts the order again.
  const std::uint64_t regains = link_.regained_events.load(std::memory_order_acquire);
  if (regains != status_order_epoch_) {
    status_order_epoch_ = regains;
    newest_machine_time_ns_ = INT64_MIN;
  }
  if (st.machine_time_ns <= newest_machine_time_ns_) {
    statuses_out_of_order_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  newest_machine_time_ns_ = st.machine_time_ns;
  StatusSnapshot s{};
  s.count = status_count_.fetch_add(1, std::memory_order_relaxed) + 1;
  s.rx_ns = rx_time.ns;
  s.motor_M = xyz(st.motor_p_M.v);
  s.table_M = xyz(st.table_p_M.v);
  s.path_M = xyz(st.path_p_M.v);
  s.state = static_cast<std::uint8_t>(st.state);
  s.reason = static_cast<std::uint8_t>(st.reason);
  s.at_rest = st.at_rest;
  s.session = st.session_id;
  s.last_sequence = st.last_sequence;
  s.seen_session = st.seen_session;
  s.controller_id = st.controller_id;
  s.playout_latency_s = st.playout_latency_s;
  status_.store(s);
}

void OperatorStationApp::on_ack(const CommandAck&, MonoTime) noexcept {
  acks_.fetch_add(1, std::memory_order_relaxed);
}

void OperatorStationApp::on_peer_alive(bool alive, MonoTime at) noexcept {
  const bool was = link_.alive.load(std::memory_order_acquire);
  if (!alive && was) {
    link_.lost_events.fetch_add(1, std::memory_order_acq_rel);
    link_.alive.store(false, std::memory_order_release);
  } else if (alive && !was) {
    link_.regained_at_ns.store(at.ns, std::memory_order_release);
    link_.regained_events.fetch_add(1, std::memory_order_acq_rel);
    link_.alive.store(true, std::memory_order_release);
  }
}

LockstepScheduler& OperatorStationApp::scheduler() {
  if (!scheduler_) throw std::logic_error("scheduler(): the station runs in real time, not lock-step");
  return *scheduler_;
}

void OperatorStationApp::step_to(MonoTime t) {
  if (mode_ != TimingMode::lockstep) throw std::logic_error("step_to(): the station runs in real time");
  // Run in chunks that fit the recorder's ring, draining between them, so a
  // simulated run however long loses no sample.
  const std::int64_t chunk_ns = static_cast<std::int64_t>(
      static_cast<double>(recorder_ ? recorder_->haptic_capacity() / 4 : 4096) * 1e9 / cfg_.haptic_rate_hz);
  while (clock_->now() < t) {
    const MonoTime next = std::min(t, clock_->now() + Nanos{chunk_ns});
    scheduler_->run_until(next);
    if (recorder_) recorder_->drain();
    watch_display();
  }
}

void OperatorStationApp::run_for(double seconds) {
  if (mode_ != TimingMode::realtime) throw std::logic_error("run_for(): the station runs in lock-step");
  if (!std::isfinite(seconds) || seconds <= 0.0) throw ConfigError("duration: must be finite and > 0 s");
  if (cfg_.realtime_priority) {
    const std::string w = lock_memory();
    if (!w.empty()) {
      spdlog::warn("operator station: {}", w);
      rt_warning_ += w;
    }
  }
  const int hp = cfg_.realtime_priority ? cfg_.haptic_priority : 0;
  const int ap = cfg_.realtime_priority ? cfg_.analysis_priority : 0;
  PeriodicThread haptic(
      "haptic", *clock_, haptic_rate_hz_, hp,
      [this](MonoTime d, std::int64_t late, std::int64_t period) { return haptic_->step(d, late, period); });
  PeriodicThread analysis(
      "analysis", *clock_, analysis_rate_hz_, ap,
      [this](MonoTime d, std::int64_t, std::int64_t) { return analysis_->step(d); }, /*catch_up=*/true,
      [this] { stencil_->prepare_thread(); });
  if (recorder_) recorder_->start_writer();
  haptic.start();
  analysis.start();
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  bool warned = false;
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!warned && haptic.rt_attempted() && analysis.rt_attempted()) {
      warned = true;
      const std::string w = haptic.rt_warning();
      if (!w.empty()) {
        spdlog::warn("operator station: haptic loop: {}", w);
        rt_warning_ += (rt_warning_.empty() ? "" : "; ") + w;
      }
    }
    watch_display();
  }
  haptic.stop();
  analysis.stop();
  if (recorder_) recorder_->stop_writer();
  haptic_timing_ = haptic.timing();
  analysis_timing_ = analysis.timing();
  device_->zero_force(clock_->now());
  watch_display();
}

void OperatorStationApp::post(const StationCommand& c) noexcept {
  if (!station_commands_.try_push(c)) spdlog::warn("operator station: command queue full, command dropped");
}

void OperatorStationApp::set_clutch(bool engaged) noexcept {
  post({StationCommandType::clutch, engaged, 0.0});
}
void OperatorStationApp::set_scale(double scale) noexcept {
  if (!std::isfinite(scale) || scale <= 0.0) {
    spdlog::error("operator station: scale {} refused: must be finite and > 0", scale);
    return;
  }
  post({StationCommandType::set_scale, false, scale});
}
void OperatorStationApp::rearm_device() noexcept {
  haptic_->request_rearm();
  post({StationCommandType::rearm_device, false, 0.0});
}
void OperatorStationApp::set_spindle(bool on, double rpm) noexcept {
  post({StationCommandType::spindle, on, rpm});
  Command c{};
  c.type = CommandType::spindle;
  c.flag = on;
  c.value = rpm;
  send_machine_command(c);
}
void OperatorStationApp::set_coolant(bool on) noexcept {
  post({StationCommandType::coolant, on, 0.0});
  Command c{};
  c.type = CommandType::coolant;
  c.flag = on;
  send_machine_command(c);
}
void OperatorStationApp::send_machine_command(Command cmd) noexcept {
  cmd.machine_id = cfg_.machine_id;
  cmd.command_id = next_command_id_++;
  machine_commands_.send_command(cmd);
}

std::string OperatorStationApp::awaiting_operator() const {
  if (analysis_->wait_cause() != WaitCause::operator_action) return "";
  if (analysis_->anchor_refused()) {
    return "machine rests where this station's model may not start (inside the part or outside the envelope): an "
           "operator must move it clear and home it";
  }
  const MachineState s = analysis_->machine_state_seen();
  const Reason r = analysis_->machine_reason_seen();
  std::string what;
  switch (s) {
    case MachineState::estop: what = "reset, enable and home it"; break;
    case MachineState::fault: what = "reset and home it"; break;
    case MachineState::needs_home: what = "home it"; break;
    case MachineState::disabled: what = "enable and home it"; break;
    default: what = r == Reason::feed_hold ? "resume it" : "clear it"; break;
  }
  return "machine " + std::string(to_string(s)) + " (" + std::string(to_string(r)) + "): an operator must " + what;
}

std::string OperatorStationApp::display_line() const {
  if (!link_.alive.load(std::memory_order_acquire)) return "LINK LOST: virtual tool held";
  switch (analysis_->wait_cause()) {
    case WaitCause::link: return "LINK LOST: virtual tool held";
    case WaitCause::machine_hold:
      return "MACHINE HOLD (" + std::string(to_string(analysis_->machine_reason_seen())) +
             "): virtual tool held until the machine is at rest";
    case WaitCause::operator_action: return "OPERATOR ACTION NEEDED: " + awaiting_operator();
    case WaitCause::other_station: return "OBSERVING: another station controls the machine";
    case WaitCause::none: break;
  }
  if (haptic_->faulted()) return "DEVICE FAULT: force zero, virtual tool held";
  const ToolSnapshot t = tool_.load();
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(3);
  os << "tool (" << t.p_M[0] << ", " << t.p_M[1] << ", " << t.p_M[2] << ") mm";
  if (t.clutch) os << " CLUTCH";
  if ((t.flags & kCollision) != 0) os << " contact";
  if ((t.flags & kSpeedLimited) != 0) os << " speed-limited";
  return os.str();
}

void OperatorStationApp::watch_display() {
  const WaitCause cause = analysis_->wait_cause();
  if (cause != was_waiting_) {
    switch (cause) {
      case WaitCause::link:
        spdlog::warn("LINK LOST: virtual tool frozen (kHeld); will re-anchor to the machine when it reports at rest");
        break;
      case WaitCause::machine_hold:
        spdlog::warn("MACHINE HOLD ({}): virtual tool frozen; will re-anchor when the machine reports at rest",
                     to_string(analysis_->machine_reason_seen()));
        break;
      case WaitCause::operator_action: spdlog::error("OPERATOR ACTION NEEDED: {}", awaiting_operator()); break;
      case WaitCause::other_station:
        spdlog::warn("OBSERVING: another station controls the machine; the virtual tool is held");
        break;
      case WaitCause::none:
        spdlog::info("re-anchored to the machine's reported rest position, new session {}", analysis_->session());
        break;
    }
    was_waiting_ = cause;
  }
  const bool faulted = haptic_->faulted();
  if (faulted != was_faulted_) {
    if (faulted) {
      spdlog::error("DEVICE FAULT ({}): force set to zero, virtual tool held until re-armed",
                    to_string(haptic_->stats().last_fault));
    } else {
      spdlog::info("device re-armed");
    }
    was_faulted_ = faulted;
  }
}

bool OperatorStationApp::summary_ok(std::string* why) const {
  std::string w;
  if (recorder_ && recorder_->drops() > 0) w += "recorder dropped " + std::to_string(recorder_->drops()) + " samples; ";
  if (haptic_->stats().fault_steps > 0) {
    w += "device fault (" + std::string(to_string(haptic_->stats().last_fault)) + ") for " +
         std::to_string(haptic_->stats().fault_steps) + " haptic steps; ";
  }
  if (why != nullptr) *why = w;
  return w.empty();
}

std::string OperatorStationApp::summary_json(const std::string& extra_json_object) const {
  nlohmann::json j;
  std::string why;
  j["ok"] = summary_ok(&why);
  j["problems"] = why;
  j["mode"] = mode_ == TimingMode::lockstep ? "lockstep" : "realtime";
  j["machine"] = cfg_.machine.name;
  j["device"] = cfg_.device.name;
  j["device_backend"] = device_->describe();
  j["contact"] = to_string(cfg_.contact);
  j["stencil"] = stencil_->describe();
  j["haptic_rate_hz"] = cfg_.haptic_rate_hz;
  j["analysis_rate_hz"] = cfg_.effective_analysis_rate_hz();
  j["scale"] = analysis_->map().scale();
  j["gains"] = {{"stiffness_n_per_mm", gains_.stiffness_n_per_mm},
                {"damping_n_s_per_mm", gains_.damping_n_s_per_mm},
                {"force_limit_n", gains_.force_limit_n},
                {"buoyancy_z_n", gains_.buoyancy_H.z()}};
  const auto& hs = haptic_->stats();
  const auto& dc = device_->counters();
  j["haptic"] = {{"steps", hs.steps},
                 {"fault_steps", hs.fault_steps},
                 {"saturated_steps", hs.saturated_steps},
                 {"max_force_n", hs.max_force_n},
                 {"tool_read_misses", hs.tool_read_misses},
                 {"device_faults", dc.faults},
                 {"device_timeouts", dc.timeouts},
                 {"device_slow_calls", dc.slow_calls},
                 {"device_non_finite", dc.non_finite},
                 {"forces_clipped", dc.force_clipped}};
  if (haptic_timing_) j["haptic"]["timing"] = loop_json(*haptic_timing_);
  const auto& as = analysis_->stats();
  static constexpr const char* kFlagNames[6] = {"speed_limited",    "accel_limited", "collision",
                                                "envelope_limited", "braking",       "held"};
  nlohmann::json flags;
  for (int b = 0; b < 6; ++b) flags[kFlagNames[b]] = as.flag_counts[b];
  j["analysis"] = {{"steps", as.steps},
                   {"setpoints_sent", as.setpoints_sent},
                   {"held_steps", as.held_steps},
                   {"step_errors", as.step_errors},
                   {"reanchors", as.reanchors},
                   {"sessions", as.sessions},
                   {"holds_seen", as.holds_seen},
                   {"holds_by_cause",
                    {{"link", as.holds_link},
                     {"machine", as.holds_machine},
                     {"refused_at_start", as.holds_refused},
                     {"operator", as.holds_operator},
                     {"other_station", as.holds_other}}},
                   {"anchors_refused", as.anchors_refused},
                   {"recoveries", as.recoveries},
                   {"awaiting_operator", awaiting_operator()},
                   {"flag_steps", flags}};
  const DurationHistogram& rt = analysis_->round_trip();
  j["link"]["executed_round_trip_ms"] = {{"count", rt.count()},
                                {"p50", static_cast<double>(rt.quantile_ns(0.5)) * 1e-6},
                                {"p99", static_cast<double>(rt.quantile_ns(0.99)) * 1e-6},
                                {"max", static_cast<double>(rt.max_ns()) * 1e-6}};
  if (analysis_timing_) j["analysis"]["timing"] = loop_json(*analysis_timing_);
  j["link"]["lost_events"] = link_.lost_events.load();
  j["link"]["regained_events"] = link_.regained_events.load();
  j["link"]["statuses_received"] = status_count_.load();
  j["link"]["statuses_out_of_order"] = statuses_out_of_order_.load();
  j["link"]["acks_received"] = acks_.load();
  if (recorder_) {
    j["recorder"] = {{"dir", recorder_->dir().string()},
                     {"haptic_rows", recorder_->haptic_rows()},
                     {"analysis_rows", recorder_->analysis_rows()},
                     {"haptic_drops", recorder_->haptic_drops()},
                     {"analysis_drops", recorder_->analysis_drops()}};
  }
  if (!rt_warning_.empty()) j["realtime_warning"] = rt_warning_;
  const auto extra = nlohmann::json::parse(extra_json_object);
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  return j.dump(2);
}

void OperatorStationApp::finish_recording(const std::string& meta_json_object) {
  if (!recorder_) return;
  recorder_->drain();
  recorder_->flush();
  recorder_->write_text("meta.json", meta_json_object);
}

}  // namespace telemill
