#include "telemill/machine_site/machine_core.hpp"

#include <algorithm>
#include <cmath>

namespace telemill::machine_site {
namespace {

std::array<double, 3> field(const MachineProfile& p, double AxisProfile::*m) {
  return {p.axis[0].*m, p.axis[1].*m, p.axis[2].*m};
}

BacklashCompensator make_backlash(const MachineProfile& p, const CoreConfig& cfg) {
  std::array<BacklashCompensator::Axis, 3> ax{};
  for (std::size_t i = 0; i < 3; ++i) {
    ax[i].backlash_mm = p.axis[i].backlash_mm;
    ax[i].speed_mm_s = cfg.backlash_speed_fraction * p.axis[i].max_speed_mm_s;
    ax[i].accel_mm_s2 = cfg.backlash_accel_fraction * p.axis[i].max_accel_mm_s2;
    ax[i].deadband_mm = 0.5 / p.axis[i].steps_per_mm;
  }
  return BacklashCompensator(ax, cfg.backlash_compensation);
}

StallCatchUp make_catchup(const MachineProfile& p, const CoreConfig& cfg) {
  std::array<StallCatchUp::Axis, 3> ax{};
  for (std::size_t i = 0; i < 3; ++i) {
    ax[i].speed_mm_s = cfg.catchup_speed_fraction * p.axis[i].max_speed_mm_s;
    ax[i].accel_mm_s2 = cfg.catchup_accel_fraction * p.axis[i].max_accel_mm_s2;
  }
  return StallCatchUp(ax);
}

const MachineProfile& checked(const MachineProfile& p, const CoreConfig& cfg) {
  validate_core_config(cfg, p);
  return p;
}

}  // namespace

MachineCore::MachineCore(const MachineProfile& profile, const CoreConfig& cfg, DriveBackend& drive, StatusSink& sink)
    : profile_(checked(profile, cfg)),
      cfg_(cfg),
      drive_(drive),
      sink_(sink),
      servo_period_(seconds_to_nanos(1.0 / cfg.servo_rate_hz)),
      status_period_(seconds_to_nanos(1.0 / cfg.status_rate_hz)),
      validator_(StreamLimits::from(cfg, profile)),
      latency_(cfg.playout_latency_s),
      traj_(field(profile, &AxisProfile::max_speed_mm_s), field(profile, &AxisProfile::max_accel_mm_s2),
            field(profile, &AxisProfile::min_mm), field(profile, &AxisProfile::max_mm)),
      backlash_(make_backlash(profile, cfg)),
      catchup_(make_catchup(profile, cfg)) {
  // Until homed the position is unknown; the path sits at the envelope's
  // centre only so that the numbers are finite.
  const MachinePoint centre(0.5 * (profile.axis[0].min_mm + profile.axis[0].max_mm),
                            0.5 * (profile.axis[1].min_mm + profile.axis[1].max_mm),
                            0.5 * (profile.axis[2].min_mm + profile.axis[2].max_mm));
  traj_.set_idle(centre);
  backlash_.reset(path_mm());
  status_.machine_id = cfg.machine_id;
}

// ---------------------------------------------------------------- ingress

void MachineCore::on_setpoint(const Setpoint& sp, MonoTime rx_time) noexcept {
  if (!setpoint_rx_.try_push(RxSetpoint{sp, rx_time})) inbox_overflow_.fetch_add(1, std::memory_order_relaxed);
}

void MachineCore::on_setpoint_refused(const Setpoint& sp, Reason why, MonoTime rx_time) noexcept {
  if (!setpoint_rx_.try_push(RxSetpoint{sp, rx_time, why})) inbox_overflow_.fetch_add(1, std::memory_order_relaxed);
}

void MachineCore::on_command(const Command& cmd, MonoTime rx_time) noexcept {
  if (!command_rx_.try_push(RxCommand{cmd, rx_time})) inbox_overflow_.fetch_add(1, std::memory_order_relaxed);
}

void MachineCore::on_link_quality(const LinkQuality& q) noexcept {
  // A handful of heartbeats say little about a link's spread; the chooser
  // widens one from a short window.
  if (q.heartbeats < 10) return;
  link_heartbeats_.store(q.heartbeats, std::memory_order_relaxed);
  link_spread_ns_.store(q.delay_spread_ns, std::memory_order_release);
}

void MachineCore::on_peer_lost(const Origin& participant, MonoTime) noexcept {
  if (!lost_rx_.try_push(participant)) inbox_overflow_.fetch_add(1, std::memory_order_relaxed);
}

void MachineCore::on_peer_alive(bool alive, MonoTime) noexcept {
  peer_alive_.store(alive, std::memory_order_release);
}

// ---------------------------------------------------------------- cycle

std::array<double, 3> MachineCore::path_mm() const noexcept {
  const MachinePoint& p = traj_.sample().p_M;
  return {p.x(), p.y(), p.z()};
}

Status MachineCore::step(MonoTime now) noexcept {
  if (now.ns < last_now_ns_) now.ns = last_now_ns_;  // a clock never runs backwards here
  last_now_ns_ = now.ns;
  Status result = Status::ok;

  // 1. Feedback at now (a simulator advances its physics to now).
  const Status rs = drive_.read(now, fb_);
  if (rs != Status::ok && state_ != MachineState::fault && state_ != MachineState::estop) {
    result = rs;
    enter_stop_state(MachineState::fault, Reason::drive_fault, now);
  }
  std::uint64_t lost = 0;
  for (const AxisFeedback& a : fb_.axis) lost += a.steps_lost;
  if (cfg_.fault_on_lost_steps && lost > counters_.steps_lost &&
      (state_ == MachineState::running || state_ == MachineState::hold || state_ == MachineState::ready)) {
    enter_stop_state(MachineState::fault, Reason::steps_lost, now);
  }

  // Tracking error: the table against the path position planned for now.
  // While a backlash gap is being taken up (and a few ms after, while the
  // impact decays) the table stands still by design: that is reported apart,
  // so the proxy bound (docs/proxy-bound.md) is checked where it applies.
  if (backlash_.slewing(0) || backlash_.slewing(1) || backlash_.slewing(2)) last_takeup_ = now;
  if (have_c_at_now_ && fb_.table_measured && (state_ == MachineState::running || state_ == MachineState::hold)) {
    Eigen::Vector3d table(fb_.axis[0].table_mm, fb_.axis[1].table_mm, fb_.axis[2].table_mm);
    const double err = (table - c_at_now_M_.v).norm();
    max_tracking_error_incl_takeup_mm_ = std::max(max_tracking_error_incl_takeup_mm_, err);
    if (now - last_takeup_ > kTakeupSettle) max_tracking_error_mm_ = std::max(max_tracking_error_mm_, err);
  }

  // 2. Peer liveliness.
  const bool alive = peer_alive_.load(std::memory_order_acquire);
  if (!alive && peer_was_alive_) {
    if (state_ == MachineState::running) enter_hold(Reason::link_lost, now);
    has_controller_ = false;
  }
  peer_was_alive_ = alive;
  // The controlling station lost while others (observers) live on.
  Origin lost_station;
  while (lost_rx_.try_pop(lost_station)) {
    if (has_controller_ && lost_station.same_participant(controller_)) {
      if (state_ == MachineState::running) enter_hold(Reason::link_lost, now);
      has_controller_ = false;
    }
  }

  // 3. Commands first (an e-stop must not wait behind setpoints), then setpoints.
  RxCommand rc;
  for (std::size_t n = 0; n < kCommandInbox && command_rx_.try_pop(rc); ++n) handle_command(rc.cmd, now);
  RxSetpoint rsp;
  for (std::size_t n = 0; n < kSetpointInbox && setpoint_rx_.try_pop(rsp); ++n) handle_setpoint(rsp, now);

  // 4. The path one servo period ahead: the step generator spreads the steps
  // over (now, now + T].
  const std::int64_t t_next = now.ns + servo_period_.count();
  const bool moving_state = state_ == MachineState::running || state_ == MachineState::hold;
  if (moving_state) {
    bool starved = false;
    counters_.executed += traj_.advance(t_next, playout_, starved);
    if (starved && state_ == MachineState::running) {
      state_ = MachineState::hold;
      reason_ = Reason::stream_starved;
      ++counters_.holds;
      end_stream(Reason::stream_starved);
    }
  }

  // 5. Motor targets with backlash compensation, to the drive. Not before
  // homing: the path means nothing until the position is known.
  const bool output = state_ == MachineState::ready || state_ == MachineState::running || state_ == MachineState::hold;
  if (output) {
    const std::array<double, 3> c = path_mm();
    const bool stalled = had_output_ && now.ns - last_target_ns_ > servo_period_.count();
    // The slews (backlash take-up, stall catch-up) advance by the time from
    // the last target to this one, not by a nominal period: after a late
    // cycle the next one may start microseconds later, and a fixed period
    // would advance them twice in that time. A late cycle then hands the
    // doubled rate to the catch-up, which the next cluster doubles again
    // (seen in the demo: 0.6 mm/s wound up to 23.6 mm/s, 80 steps lost).
    // After a stall nothing was taken up meanwhile: the take-up goes on from
    // here, one period at a time. On time, this is exactly the servo period.
    const double dt_s = had_output_ && !stalled
                            ? to_seconds(Nanos{std::max<std::int64_t>(t_next - last_target_ns_, 0)})
                            : to_seconds(servo_period_);
    const std::array<double, 3>& o = backlash_.update(c, dt_s);
    DriveTargets t;
    for (std::size_t i = 0; i < 3; ++i) t.motor_mm[i] = c[i] + o[i];
    if (stalled) {
      // A stall: take the generator as it is and come back to the path.
      std::array<double, 3> rate{};
      for (std::size_t i = 0; i < 3; ++i) {
        rate[i] = traj_.sample().v_M[static_cast<int>(i)] + backlash_.offset_speed_mm_s()[i];
      }
      catchup_.resync(t.motor_mm, rate, fb_, to_seconds(Nanos{t_next - now.ns}));
      ++stall_resyncs_;
    } else {
      catchup_.update(dt_s);
    }
    for (std::size_t i = 0; i < 3; ++i) t.motor_mm[i] += catchup_.offset_mm()[i];
    t.t_ns = t_next;
    const Status ws = drive_.write(now, t);
    if (ws != Status::ok) {
      result = ws;
      enter_stop_state(MachineState::fault, Reason::drive_fault, now);
    }
    had_output_ = true;
    last_target_ns_ = t_next;
  } else {
    catchup_.reset();
    had_output_ = false;
  }
  c_at_now_M_ = traj_.sample().p_M;
  have_c_at_now_ = true;

  // 6. Status at its own rate.
  fill_status(now);
  if (now.ns >= next_status_ns_) {
    sink_.publish_status(status_);
    next_status_ns_ = next_status_ns_ == INT64_MIN || now.ns - next_status_ns_ > status_period_.count()
                          ? now.ns + status_period_.count()
                          : next_status_ns_ + status_period_.count();
  }
  return result;
}

// ---------------------------------------------------------------- setpoints

bool MachineCore::accepts_fresh_stream() const noexcept {
  if (feed_hold_latched_ || !peer_alive_.load(std::memory_order_acquire)) return false;
  return state_ == MachineState::ready || (state_ == MachineState::hold && at_rest());
}

bool MachineCore::may_drive(const Origin& o) const noexcept {
  // A running session belongs to the writer that opened it; between
  // sessions the controlling participant may open the next one.
  if (state_ == MachineState::running && validator_.active()) return o == session_origin_;
  return !has_controller_ || o.same_participant(controller_);
}

void MachineCore::bind_controller(const Origin& o) noexcept {
  controller_ = o;
  has_controller_ = true;
}

void MachineCore::count_refusal(Reason r) noexcept {
  ++counters_.rejected_total;
  ++counters_.rejected[static_cast<std::size_t>(r)];
}

void MachineCore::handle_setpoint(const RxSetpoint& in, MonoTime now) noexcept {
  const Setpoint& sp = in.sp;
  MonoTime rx = in.rx;
  // A stranger's sample is refused before it is looked at: it can neither
  // hold the machine nor move it, and it is not one of the stream's
  // received setpoints (it shows under rejected[foreign_writer] alone).
  if (!may_drive(sp.origin)) return count_refusal(Reason::foreign_writer);
  seen_session_ = sp.session_id;
  ++counters_.received;
  // Receipt times come from this host's clock; a transport cannot receive in
  // the future, and a backlog older than a minute is not plausible. Clamping
  // keeps every later time sum far from overflow.
  rx.ns = std::clamp(rx.ns, now.ns - 60'000'000'000, now.ns);
  Reason r = validator_.check_content(sp);
  if (r == Reason::none) r = in.refused;
  if (r != Reason::none) return reject(r, now);
  if (!validator_.active()) note_late_after_end(sp, rx);

  if (state_ == MachineState::running && validator_.active()) {
    r = validator_.check_next(sp, rx);
    if (r != Reason::none) return reject(r, now);
    std::int64_t late_ns = 0;
    validator_.lateness_ns(sp, rx, late_ns);  // checked by check_next
    validator_.note_lateness(late_ns);
    PlayoutEntry e;
    e.p_M = sp.p_M;
    e.sequence = sp.sequence;
    // t0 + L + (src_k - src_0); check_next bounded every term.
    e.play_ns = validator_.t0_ns() + seconds_to_nanos(latency_s_).count() + (sp.source_time_ns - validator_.src0_ns());
    if (!playout_.push(e)) return reject(Reason::playout_overflow, now);
    validator_.accept(sp);
    return;
  }

  if (!accepts_fresh_stream()) return reject(Reason::not_accepting_motion, now);
  if (validator_.is_retired(sp.session_id)) return reject(Reason::wrong_session, now);
  r = validator_.check_start(sp, traj_.sample().p_M);
  if (r != Reason::none) {
    validator_.retire(sp.session_id);  // a stream that starts with a jump never runs
    return reject(r, now);
  }
  // A fresh stream: its latency is fixed now, on the machine clock.
  const std::int64_t spread_ns = link_spread_ns_.load(std::memory_order_acquire);
  const double spread_s = spread_ns < 0 ? -1.0 : static_cast<double>(spread_ns) * 1e-9;
  latency_s_ = latency_.choose(static_cast<double>(sp.period_ns) * 1e-9, spread_s,
                               link_heartbeats_.load(std::memory_order_relaxed));
  if (streams_total_ < kStreamRecords) {
    StreamRecord& rec = streams_[streams_total_];
    rec = StreamRecord{};
    rec.latency_s = latency_s_;
    rec.link_spread_s = spread_s;
  }
  ++streams_total_;
  const double stale_s = cfg_.stale_after_s < 0.0 ? latency_s_ : cfg_.stale_after_s;
  validator_.begin(sp, rx, seconds_to_nanos(stale_s).count());
  session_origin_ = sp.origin;
  bind_controller(sp.origin);
  PlayoutEntry first;
  first.p_M = sp.p_M;
  first.sequence = sp.sequence;
  first.play_ns = rx.ns + seconds_to_nanos(latency_s_).count();
  playout_.clear();
  traj_.start_stream(first, validator_.period_ns());
  state_ = MachineState::running;
  reason_ = Reason::none;
}

void MachineCore::note_late_after_end(const Setpoint& sp, MonoTime rx) noexcept {
  // A setpoint of the stream that just ended, from its own writer, arriving
  // after the end: a stream that starved never accepted its latest setpoint,
  // so without this the next stream's latency would not cover it.
  if (streams_total_ == 0 || sp.session_id != validator_.session() || !(sp.origin == session_origin_)) return;
  std::int64_t late_ns = 0;
  if (!validator_.lateness_ns(sp, rx, late_ns) || late_ns <= 0) return;
  const double late_s = static_cast<double>(late_ns) * 1e-9;
  latency_.observe_late(late_s);
  if (StreamRecord* rec = current_record()) rec->late_after_end_s = std::max(rec->late_after_end_s, late_s);
}

void MachineCore::reject(Reason r, MonoTime now) noexcept {
  count_refusal(r);
  // Never skip: a stream with a bad setpoint stops (the next one would jump).
  if (state_ == MachineState::running) enter_hold(r, now);
}

StreamRecord* MachineCore::current_record() noexcept {
  if (streams_total_ == 0 || streams_total_ > kStreamRecords) return nullptr;
  return &streams_[streams_total_ - 1];
}

void MachineCore::end_stream(Reason why) noexcept {
  if (validator_.active()) {
    const double worst_late_s = static_cast<double>(validator_.max_lateness_ns()) * 1e-9;
    latency_.observe_stream(worst_late_s);
    if (StreamRecord* rec = current_record()) {
      rec->worst_late_s = worst_late_s;
      rec->ended_by = why;
      rec->ended = true;
    }
    validator_.end();
    // Its setpoints still in flight must not reopen it mid-stream: a stream
    // opens only with a new session, at the point the machine rests at.
    validator_.retire(validator_.session());
  }
}

void MachineCore::enter_hold(Reason r, MonoTime now) noexcept {
  if (state_ == MachineState::running) {
    counters_.executed += traj_.begin_hold(now.ns, playout_);
    ++counters_.holds;
    end_stream(r);
    state_ = MachineState::hold;
    reason_ = r;
  } else if (state_ == MachineState::hold && r == Reason::feed_hold) {
    reason_ = r;
  }
}

void MachineCore::enter_stop_state(MachineState s, Reason r, MonoTime now) noexcept {
  // Step output stops at once; the path freezes where it is.
  drive_.stop_output(now);
  traj_.set_idle(traj_.sample().p_M);
  playout_.clear();
  end_stream(r);
  state_ = s;
  reason_ = r;
  homed_ = false;  // steps may have been lost
  spindle_on_ = false;
  coolant_on_ = false;
}

// ---------------------------------------------------------------- status

void MachineCore::fill_status(MonoTime now) noexcept {
  MachineStatus& s = status_;
  s.machine_id = cfg_.machine_id;
  s.machine_time_ns = now.ns;
  s.state = state_;
  s.reason = reason_;
  const std::array<double, 3>& o = backlash_.offset_mm();
  Eigen::Vector3d table;
  Eigen::Vector3d motor;
  for (int i = 0; i < 3; ++i) {
    const AxisFeedback& a = fb_.axis[static_cast<std::size_t>(i)];
    table[i] = a.table_mm;
    motor[i] = a.motor_mm - o[static_cast<std::size_t>(i)];  // compensation removed
  }
  s.table_p_M = MachinePoint(table);
  s.motor_p_M = MachinePoint(motor);
  s.path_p_M = traj_.sample().p_M;
  s.session_id = validator_.session();
  s.last_sequence = traj_.last_sequence();
  s.seen_session = seen_session_;
  s.controller_id = has_controller_ ? controller_id(controller_) : 0;
  s.playout_depth = static_cast<std::uint32_t>(playout_.size());
  s.playout_latency_s = latency_s_;
  s.max_tracking_error_mm = max_tracking_error_mm_;
  s.spindle_rpm = spindle_rpm_;
  s.spindle_on = spindle_on_;
  s.coolant_on = coolant_on_;
  // At rest means a new stream may open at the reported motor position: the
  // path stands still with nothing to play, no slew is under way, and the
  // motors have caught up with the path to within the start tolerance.
  bool settled = at_rest() && playout_.size() == 0 && !catchup_.active();
  const MachinePoint& path = traj_.sample().p_M;
  for (int i = 0; i < 3 && settled; ++i) {
    settled = !backlash_.slewing(i) &&
              std::fabs(motor[i] - path[i]) <= 0.75 * validator_.limits().jump_tolerance_mm[static_cast<std::size_t>(i)];
  }
  s.at_rest = settled;
  counters_.steps_commanded = 0;
  counters_.steps_taken = 0;
  std::uint64_t lost = 0;
  for (const AxisFeedback& a : fb_.axis) {
    counters_.steps_commanded += a.steps_commanded;
    counters_.steps_taken += a.steps_taken;
    lost += a.steps_lost;
  }
  counters_.steps_lost = lost;
  counters_.inbox_overflow = inbox_overflow_.load(std::memory_order_relaxed);
  s.counters = counters_;
}

}  // namespace telemill::machine_site
