#include "telemill/operator_station/analysis_loop.hpp"

#include <algorithm>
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
    wait_cause_.store(static_cast<std::uint8_t>(WaitCause::machine_hold), std::memory_order_release);
  }
  publish_tool();
}

void AnalysisLoop::hold_for(WaitCause cause, std::int64_t after_ns) noexcept {
  if (!waiting_for_status_) {
    ++stats_.holds_seen;
    switch (cause) {
      case WaitCause::link: ++stats_.holds_link; break;
      case WaitCause::machine_hold: ++stats_.holds_machine; break;
      case WaitCause::operator_action: ++stats_.holds_operator; break;
      case WaitCause::other_station: ++stats_.holds_other; break;
      case WaitCause::none: break;
    }
    recovering_ = true;
    // The machine told of this stop itself: anchor only on a status sent
    // after it saw this session, lest points still in flight move it again.
    need_fresh_ = cause == WaitCause::machine_hold && sent_in_session_;
  }
  waiting_for_status_ = true;
  reanchor_after_ns_ = std::max(reanchor_after_ns_, after_ns);
  wait_cause_.store(static_cast<std::uint8_t>(cause), std::memory_order_release);
}

namespace {
bool needs_operator(MachineState s, Reason r) {
  return s == MachineState::estop || s == MachineState::fault || s == MachineState::needs_home ||
         s == MachineState::disabled || (s == MachineState::hold && r == Reason::feed_hold);
}
}  // namespace

bool AnalysisLoop::other_controls(const StatusSnapshot& st) const noexcept {
  const std::uint64_t own = own_id_.load(std::memory_order_acquire);
  // Once another station took control this one observes, even after that
  // station has gone: driving again is its operator's decision (take
  // control), never the side effect of someone else leaving.
  return own != 0 && (yielded_ || (st.controller_id != 0 && st.controller_id != own));
}

bool AnalysisLoop::stream_stopped(const StatusSnapshot& st) noexcept {
  const auto ms = static_cast<MachineState>(st.state);
  const auto why = static_cast<Reason>(st.reason);
  if (other_controls(st)) {
    yielded_ = true;
    hold_for(WaitCause::other_station, st.rx_ns);
    return true;
  }
  // Only a status sent after the machine saw this session says anything about it.
  const bool fresh = st.seen_session == session_;
  if (st.session == session_ && ms == MachineState::running) {
    if (!confirmed_ && stats_.first_confirmed_ns < 0) stats_.first_confirmed_ns = st.rx_ns;
    confirmed_ = true;
    return false;
  }
  if (needs_operator(ms, why) && (fresh || confirmed_)) {
    hold_for(WaitCause::operator_action, st.rx_ns);
    return true;
  }
  if (confirmed_ && st.session == session_) {
    hold_for(WaitCause::machine_hold, st.rx_ns);  // the machine ended this session: it holds
    return true;
  }
  if (fresh && st.session != session_ && st.at_rest) {
    // The machine saw this session and never began it: its first point was refused.
    ++stats_.holds_refused;
    hold_for(WaitCause::machine_hold, st.rx_ns);
    return true;
  }
  if (confirmed_ && st.session != session_) {
    hold_for(WaitCause::machine_hold, st.rx_ns);  // another session runs, or the machine restarted
    return true;
  }
  return false;
}

bool AnalysisLoop::anchorable(const StatusSnapshot& st) const noexcept {
  const auto ms = static_cast<MachineState>(st.state);
  if (st.count == 0 || st.rx_ns < reanchor_after_ns_ || !st.at_rest || other_controls(st)) return false;
  if (!(ms == MachineState::ready || ms == MachineState::hold) || needs_operator(ms, static_cast<Reason>(st.reason))) {
    return false;
  }
  // A status from before the machine saw this station's newest session may
  // describe a machine that has since started moving on it.
  return !need_fresh_ || st.seen_session == session_;
}

void AnalysisLoop::note_round_trip(const StatusSnapshot& st) noexcept {
  if (st.session != session_ || st.last_sequence == 0 || st.last_sequence == rtt_seen_seq_) return;
  const std::size_t i = static_cast<std::size_t>(st.last_sequence % kSentRing);
  if (sent_seq_[i] != st.last_sequence) return;
  rtt_seen_seq_ = st.last_sequence;
  const std::int64_t lag_ns = st.rx_ns - sent_ns_[i] - std::llround(st.playout_latency_s * 1e9);
  if (lag_ns >= 0) round_trip_.add(lag_ns);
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
  const bool new_status = last_status_.count != last_status_count_;
  last_status_count_ = last_status_.count;
  if (new_status) {
    machine_state_seen_.store(last_status_.state, std::memory_order_release);
    machine_reason_seen_.store(last_status_.reason, std::memory_order_release);
    note_round_trip(last_status_);
  }

  const bool alive = link_.alive.load(std::memory_order_acquire);
  const std::uint64_t regains = link_.regained_events.load(std::memory_order_acquire);
  if (!alive) hold_for(WaitCause::link, now.ns);
  if (regains != seen_regains_) {
    seen_regains_ = regains;
    hold_for(WaitCause::link, link_.regained_at_ns.load(std::memory_order_acquire));
  }
  if (alive && !waiting_for_status_ && new_status) (void)stream_stopped(last_status_);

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
    // Only a machine at rest that knows where it is can be anchored to: a
    // restarted, un-homed machine (DISABLED, NEEDS_HOME) or a faulted one
    // reports a position that means nothing, and a moving one a position it
    // has already left, so the tool stays held until such a status comes.
    if (new_status && other_controls(last_status_)) {
      yielded_ = yielded_ || recovering_;
      wait_cause_.store(static_cast<std::uint8_t>(WaitCause::other_station), std::memory_order_release);
    } else if (new_status && needs_operator(static_cast<MachineState>(last_status_.state),
                                            static_cast<Reason>(last_status_.reason))) {
      wait_cause_.store(static_cast<std::uint8_t>(WaitCause::operator_action), std::memory_order_release);
    }
    VirtualTool at_rest = vt_;
    at_rest.p_M = MachinePoint(vec(last_status_.path_M));
    at_rest.step_M = MachineVec{};
    at_rest.flags = 0;
    const bool may_anchor = anchorable(last_status_);
    // The station drives only from a point its own model calls free: a
    // machine resting inside the part or outside the envelope (moved by
    // hand, or homed elsewhere) must be cleared by an operator first.
    const bool free_here = !may_anchor || model_.check_state(at_rest, setup_.period_s) == Status::ok;
    if (may_anchor && !free_here && new_status) {
      ++stats_.anchors_refused;
      anchor_refused_.store(true, std::memory_order_release);
      wait_cause_.store(static_cast<std::uint8_t>(WaitCause::operator_action), std::memory_order_release);
    }
    if (may_anchor && free_here) {
      // Re-anchor to the point the machine's path rests at; the grip maps
      // onto it, so neither the tool nor the force jumps. A new stream starts.
      vt_ = at_rest;
      anchor_refused_.store(false, std::memory_order_release);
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
      if (recovering_) ++stats_.recoveries;
      recovering_ = false;
      waiting_for_status_ = false;
      sent_in_session_ = false;
      confirmed_ = false;
      wait_cause_.store(static_cast<std::uint8_t>(WaitCause::none), std::memory_order_release);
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
    sent_in_session_ = true;
    const std::size_t i = static_cast<std::size_t>(sp.sequence % kSentRing);
    sent_seq_[i] = sp.sequence;
    sent_ns_[i] = now.ns;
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
