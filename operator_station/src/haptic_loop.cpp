#include "telemill/operator_station/haptic_loop.hpp"

#include "telemill/operator_station/recorder.hpp"

namespace telemill {

HapticLoop::HapticLoop(const Clock& clock, HapticDevice& device, const CouplingGains& gains,
                       const Seqlock<ToolSnapshot>& tool, Seqlock<GripSnapshot>& grip, Recorder* recorder)
    : clock_(clock), device_(device), gains_(gains), tool_(tool), grip_(grip), recorder_(recorder) {}

std::int64_t HapticLoop::step(MonoTime now, std::int64_t wake_late_ns, std::int64_t period_ns) noexcept {
  const MonoTime t_begin = clock_.now();
  ++stats_.steps;
  if (rearm_.exchange(false, std::memory_order_acq_rel) && faulted_.load(std::memory_order_relaxed)) {
    faulted_.store(false, std::memory_order_release);
    ++epoch_;
  }

  DeviceSample s{};
  const Status rst = device_.read(now, s);
  if (rst != Status::ok && !faulted_.load(std::memory_order_relaxed)) {
    faulted_.store(true, std::memory_order_release);
    stats_.last_fault = rst;
  }
  const bool fault = faulted_.load(std::memory_order_relaxed);

  if (!tool_.try_load(last_tool_)) ++stats_.tool_read_misses;
  const ToolSnapshot& tool = last_tool_;

  HapticRecord rec{};
  rec.t_ns = now.ns;
  rec.device_status = static_cast<std::uint8_t>(rst);
  rec.tool_flags = tool.flags;
  rec.tool_M = tool.p_M;
  rec.fault = fault;
  rec.wake_late_ns = wake_late_ns;
  rec.period_ns = period_ns;

  HapticForce f_H{};
  bool saturated = false;
  if (!fault && rst == Status::ok && tool.valid && tool.epoch == epoch_) {
    // Tool into haptic space through the analysis loop's current map.
    const Eigen::Vector3d tool_H = (vec(tool.p_M) - vec(tool.offset_M)) * tool.scale;
    const Eigen::Vector3d v_tool_H = tool.period_s > 0.0
                                         ? Eigen::Vector3d(vec(tool.step_M) * (tool.scale / tool.period_s))
                                         : Eigen::Vector3d::Zero();
    rec.tool_H = xyz(tool_H);
    if (tool.clutch) {
      // Clutch held: the device moves freely (weight still cancelled).
      f_H = gains_.buoyancy_H;
    } else {
      CouplingOutput out{};
      if (coupling_force(gains_, s.p_H, s.v_H, HapticPoint(tool_H), HapticVec(v_tool_H), out) == Status::ok) {
        f_H = out.f_H;
        saturated = out.saturated;
      }
    }
  }
  // Zero on any fault; write() also clips to the device limit.
  device_.write(f_H, now);
  const HapticForce& sent = device_.last_force_H();
  const double mag = sent.norm();
  if (mag > stats_.max_force_n) stats_.max_force_n = mag;
  if (saturated) ++stats_.saturated_steps;
  if (fault) ++stats_.fault_steps;

  GripSnapshot g{};
  g.t_ns = now.ns;
  g.device_status = static_cast<std::uint8_t>(rst);
  g.epoch = epoch_;
  if (rst == Status::ok && !fault) {
    g.p_H = xyz(s.p_H.v);
    g.v_H = xyz(s.v_H.v);
    g.valid = true;
    g.button = s.button;
  }
  grip_.store(g);

  if (recorder_ != nullptr) {
    rec.p_H = g.p_H;
    rec.v_H = g.v_H;
    rec.grip_M = xyz((vec(g.p_H) / tool.scale) + vec(tool.offset_M));
    rec.f_H = xyz(sent.v);
    rec.saturated = saturated;
    rec.body_ns = (clock_.now() - t_begin).count();
    recorder_->push(rec);
  }
  return (clock_.now() - t_begin).count();
}

}  // namespace telemill
