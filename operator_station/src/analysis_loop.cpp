#include "telemill/operator_station/analysis_loop.hpp"

#include <cmath>
#include <limits>

#include "telemill/operator_station/recorder.hpp"

namespace telemill {

AnalysisLoop::AnalysisLoop(const Clock& clock, const VirtualToolModel& model, AnalysisSetup setup, HapticMachineMap map,
                           VirtualTool initial, const Seqlock<GripSnapshot>& grip, Seqlock<ToolSnapshot>& tool,
                           const Seqlock<StatusSnapshot>& status, const LinkState& link,
                           SpscRing<StationCommand>& commands, SetpointSink& sink, Recorder* recorder)
    : clock_(clock),
      model_(model),
      setup_(setup),
      map_(map),
      vt_(initial),
      grip_(grip),
      tool_(tool),
      status_(status),
      link_(link),
      commands_(commands),
      sink_(sink),
      recorder_(recorder),
      session_(setup.first_session) {
  seen_regains_ = link.regained_events.load(std::memory_order_acquire);
  if (setup.anchor_on_first_status) {
    waiting_for_status_ = true;
    reanchor_after_ns_ = std::numeric_limits<std::int64_t>::min();
  }
  publish_tool();
}

void AnalysisLoop::publish_tool() noexcept {
  ToolSnapshot s{};
  s.p_M = xyz(vt_.p_M.v);
  s.step_M = xyz(vt_.step_M.v);
  s.period_s = setup_.period_s;
  s.scale = map_.scale();
  s.offset_M = xyz(map_.clutch_offset_M().v);
  s.flags = vt_.flags;
  s.clutch = clutch_;
  s.epoch = anchored_epoch_;
  s.valid = true;
  tool_.store(s);
}

void AnalysisLoop::apply_commands(const GripSnapshot& grip) noexcept {
  StationCommand c{};
  while (commands_.try_pop(c)) {
    switch (c.type) {
      case StationCommandType::clutch:
        clutch_ = c.flag;
        if (grip.valid) map_.anchor(HapticPoint(vec(grip.p_H)), vt_.p_M);
        break;
      case StationCommandType::set_scale:
        if (grip.valid) map_.set_scale(c.value, HapticPoint(vec(grip.p_H)));
        break;
      case StationCommandType::spindle:
        vt_.spindle_on = c.flag;
        vt_.spindle_rpm = c.flag ? c.value : 0.0;
        break;
      case StationCommandType::coolant: vt_.coolant_on = c.flag; break;
      case StationCommandType::rearm_device:
        break;  // handled by the haptic loop; the map re-anchors when the grip is valid again
    }
  }
}

void AnalysisLoop::count_flags() noexcept {
  for (int b = 0; b < 6; ++b) {
    if ((vt_.flags & (1u << b)) != 0) ++stats_.flag_counts[b];
  }
}

std::int64_t AnalysisLoop::step(MonoTime now) noexcept {
  const MonoTime t_begin = clock_.now();
  ++stats_.steps;
  GripSnapshot g = last_grip_;
  if (!grip_.try_load(g)) ++stats_.grip_read_misses;
  last_grip_ = g;
  apply_commands(g);
  StatusSnapshot st{};
  if (status_.try_load(st)) last_status_ = st;

  const bool alive = link_.alive.load(std::memory_order_acquire);
  const std::uint64_t regains = link_.regained_events.load(std::memory_order_acquire);
  if (regains != seen_regains_) {
    seen_regains_ = regains;
    waiting_for_status_ = true;
    reanchor_after_ns_ = link_.regained_at_ns.load(std::memory_order_acquire);
  }

  MachinePoint target_M = vt_.p_M;
  Status step_st = Status::ok;
  bool send = true;
  const HapticPoint grip_H(vec(g.p_H));
  if (!alive) {
    // Link lost: freeze. The machine site holds on its own (starved stream).
    vt_.step_M = MachineVec{};
    vt_.flags = kHeld;
    send = false;
  } else if (waiting_for_status_) {
    // Only a machine that knows where it is can be anchored to: a restarted,
    // un-homed machine (DISABLED, NEEDS_HOME) or a faulted one reports a
    // position that means nothing, so the tool stays held until it is homed.
    const auto ms = static_cast<MachineState>(last_status_.state);
    const bool homed = ms == MachineState::ready || ms == MachineState::running || ms == MachineState::hold;
    if (last_status_.count > 0 && last_status_.rx_ns >= reanchor_after_ns_ && homed) {
      // Re-anchor to where the machine says it is; the grip maps onto that
      // point, so neither the tool nor the force jumps. A new stream starts.
      vt_.p_M = MachinePoint(vec(last_status_.motor_M));
      vt_.step_M = MachineVec{};
      vt_.flags = 0;
      if (g.valid) {
        map_.anchor(grip_H, vt_.p_M);
        anchored_epoch_ = g.epoch;
      }
      if (stats_.reanchors > 0 || !setup_.anchor_on_first_status || stats_.setpoints_sent > 0) {
        ++session_;
        ++stats_.sessions;
      }
      sequence_ = 0;
      ++stats_.reanchors;
      waiting_for_status_ = false;
      open_stream_ = true;
    } else {
      vt_.step_M = MachineVec{};
      vt_.flags = kHeld;
      send = false;
    }
  } else if (open_stream_) {
    // A stream opens with the point the machine is at (it refuses a first
    // setpoint anywhere else): one period at rest, then the tool moves.
    vt_.step_M = MachineVec{};
    vt_.flags = 0;
    open_stream_ = false;
  } else if (!g.valid) {
    // Device fault: bring the tool to rest within the machine's limits.
    step_st = model_.step(vt_.p_M, setup_.period_s, vt_);
    vt_.flags |= kHeld;
  } else if (clutch_) {
    step_st = model_.step(vt_.p_M, setup_.period_s, vt_);
    if (g.valid) {
      map_.anchor(grip_H, vt_.p_M);  // the grip re-homes; the tool stays
      anchored_epoch_ = g.epoch;
    }
  } else {
    if (g.epoch != anchored_epoch_) {
      map_.anchor(grip_H, vt_.p_M);  // re-armed after a fault: the grip maps onto the tool, no kick
      anchored_epoch_ = g.epoch;
    }
    target_M = map_.to_machine(grip_H);
    step_st = model_.step(target_M, setup_.period_s, vt_);
  }
  if (step_st != Status::ok) {
    ++stats_.step_errors;
    vt_.flags |= kHeld;
    send = false;  // the model kept the tool; the machine holds if the stream pauses
  }
  link_held_.store(!alive || waiting_for_status_, std::memory_order_release);
  if ((vt_.flags & kHeld) != 0) ++stats_.held_steps;
  count_flags();
  publish_tool();

  if (send) {
    Setpoint sp{};
    sp.machine_id = setup_.machine_id;
    sp.session_id = session_;
    sp.sequence = ++sequence_;
    sp.source_time_ns = now.ns;
    sp.period_ns = std::llround(setup_.period_s * 1e9);
    sp.p_M = vt_.p_M;
    sp.spindle_rpm = vt_.spindle_rpm;
    sp.spindle_on = vt_.spindle_on;
    sp.coolant_on = vt_.coolant_on;
    sp.limiter_flags = vt_.flags;
    sink_.send_setpoint(sp);
    ++stats_.setpoints_sent;
  }

  if (recorder_ != nullptr) {
    AnalysisRecord r{};
    r.t_ns = now.ns;
    r.target_M = xyz(target_M.v);
    r.tool_M = xyz(vt_.p_M.v);
    r.step_M = xyz(vt_.step_M.v);
    r.flags = vt_.flags;
    r.step_status = static_cast<std::uint8_t>(step_st);
    r.session = session_;
    r.sequence = send ? sequence_ : 0;
    r.clutch = clutch_;
    r.link_up = alive;
    r.grip_valid = g.valid;
    r.has_machine = last_status_.count > 0;
    r.machine_rx_ns = last_status_.rx_ns;
    r.machine_M = last_status_.motor_M;
    r.machine_state = last_status_.state;
    r.scale = map_.scale();
    r.body_ns = (clock_.now() - t_begin).count();
    recorder_->push(r);
  }
  return (clock_.now() - t_begin).count();
}

}  // namespace telemill
