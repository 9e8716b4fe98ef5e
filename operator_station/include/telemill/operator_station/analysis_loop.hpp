#pragma once
// The analysis loop body (thesis §5.6): latest grip -> machine space ->
// VirtualToolModel::step (speed limit, decollide, speed limit) -> setpoint to
// the output, once per machine update period. Single writer of the virtual
// tool and of the haptic<->machine map.
//
// Holding: when the grip is invalid (device fault) the tool is brought to
// rest within the machine's limits and flagged kHeld. When the link is lost
// the tool freezes (kHeld) and no setpoint is sent; after the link returns,
// the first fresh machine status re-anchors tool and map to the machine's
// reported position (no jump: the grip now maps onto that point) and a new
// session starts.

#include <atomic>
#include <cstdint>

#include "telemill/core/analysis.hpp"
#include "telemill/core/mapping.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/core/spsc_ring.hpp"
#include "telemill/operator_station/commands.hpp"
#include "telemill/operator_station/seqlock.hpp"
#include "telemill/operator_station/snapshots.hpp"

namespace telemill {

class Recorder;

// Link state as the transport reports it (written by the transport thread).
struct LinkState {
  std::atomic<bool> alive{true};
  std::atomic<std::uint64_t> lost_events{0};
  std::atomic<std::uint64_t> regained_events{0};
  std::atomic<std::int64_t> regained_at_ns{0};
};

struct AnalysisStats {
  std::uint64_t steps{0};
  std::uint64_t setpoints_sent{0};
  std::uint64_t held_steps{0};
  std::uint64_t step_errors{0};  // VirtualToolModel::step returned non-ok
  std::uint64_t reanchors{0};
  std::uint64_t sessions{1};
  std::uint64_t flag_counts[6]{};  // per LimiterFlag bit
  std::uint64_t grip_read_misses{0};
};

struct AnalysisSetup {
  std::uint32_t machine_id{1};
  std::uint64_t first_session{1};
  double period_s{1.0 / 30.0};
  bool anchor_on_first_status{false};
};

class AnalysisLoop {
 public:
  AnalysisLoop(const Clock& clock, const VirtualToolModel& model, AnalysisSetup setup, HapticMachineMap map,
               VirtualTool initial, const Seqlock<GripSnapshot>& grip, Seqlock<ToolSnapshot>& tool,
               const Seqlock<StatusSnapshot>& status, const LinkState& link, SpscRing<StationCommand>& commands,
               SetpointSink& sink, Recorder* recorder);

  // One iteration at `now`; returns its duration by the clock, ns.
  std::int64_t step(MonoTime now) noexcept;

  // Read from the loop's thread or after it stopped.
  const AnalysisStats& stats() const noexcept { return stats_; }
  const VirtualTool& tool() const noexcept { return vt_; }
  const HapticMachineMap& map() const noexcept { return map_; }
  std::uint64_t session() const noexcept { return session_; }
  bool link_held() const noexcept { return link_held_.load(std::memory_order_acquire); }
  double period_s() const noexcept { return setup_.period_s; }

 private:
  void apply_commands(const GripSnapshot& grip) noexcept;
  void publish_tool() noexcept;
  void count_flags() noexcept;

  const Clock& clock_;
  const VirtualToolModel& model_;
  AnalysisSetup setup_;
  HapticMachineMap map_;
  VirtualTool vt_;
  const Seqlock<GripSnapshot>& grip_;
  Seqlock<ToolSnapshot>& tool_;
  const Seqlock<StatusSnapshot>& status_;
  const LinkState& link_;
  SpscRing<StationCommand>& commands_;
  SetpointSink& sink_;
  Recorder* recorder_;

  GripSnapshot last_grip_{};
  StatusSnapshot last_status_{};
  bool clutch_{false};
  std::uint32_t anchored_epoch_{0};
  bool waiting_for_status_{false};  // re-anchor pending
  bool open_stream_{true};          // the next setpoint opens a session: send the rest point first
  std::int64_t reanchor_after_ns_{0};
  std::uint64_t seen_regains_{0};
  std::uint64_t session_{1};
  std::uint64_t sequence_{0};
  std::atomic<bool> link_held_{false};
  AnalysisStats stats_{};
};

}  // namespace telemill
