#pragma once
// GuardedInbox: a MachineInbox between a transport (the link, the CSV
// replay) and the machine core that runs the part guard on every setpoint.
//
// For each setpoint it checks the move from the previous setpoint it passed
// of the same stream (writer origin and session) to this one, extended by
// the machine's own braking from it: a hold that starts at this setpoint
// brakes on, direction kept, by the stream's period and the profile's
// acceleration limits (the core's Trajectory does exactly that), and the
// stop lies on the same line, so one straight move covers both. The first
// point of a stream gets check_point(). A move that enters the part goes to
// the core as refused (Reason::inside_stencil), so the stream holds without
// playing it, and every hold the machine can then start brakes on a path
// the guard checked. Everything else (commands, peer liveliness, link
// quality) is forwarded as it came.
//
// Threads: on_setpoint from one transport thread at a time (as the core
// requires), the refusal log read from one other thread. No locks, no
// allocation per setpoint: a few stream slots, a ring of refusal records.

#include <array>
#include <atomic>
#include <cstdint>

#include "telemill/core/messages.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/spsc_ring.hpp"
#include "telemill/machine_site/machine_core.hpp"
#include "telemill/machine_site/part_guard.hpp"

namespace telemill::machine_site {

// A refused setpoint, for the log (read off the transport thread).
struct GuardRefusal {
  std::uint64_t session_id{0};
  std::uint64_t sequence{0};
  MachinePoint from_M{};  // the previous point passed (= to_M for a first point)
  MachinePoint to_M{};    // the setpoint
  MachinePoint stop_M{};  // where braking from it would stop: the end of the move checked
  GuardHit hit{GuardHit::none};
  double depth_mm{0.0};  // NaN when not known
  bool first_point{false};
  MonoTime rx{};
};

struct GuardCounts {
  std::uint64_t checked{0};       // setpoints the guard judged
  std::uint64_t passed{0};        // forwarded to the core as received
  std::uint64_t refused{0};       // forwarded as refused
  std::uint64_t first_points{0};  // judged by check_point (a stream it had not seen)
  std::uint64_t forgotten{0};     // refused because the stream's slot was reused meanwhile
  std::uint64_t log_overflow{0};  // refusals not recorded for the log (ring full)
};

class GuardedInbox final : public MachineInbox {
 public:
  static constexpr std::size_t kSlots = 8;       // streams followed at once
  static constexpr std::size_t kForgotten = 32;  // streams remembered as dropped from a slot
  static constexpr std::size_t kLogRing = 64;

  // core and guard must outlive the inbox. The profile gives the braking
  // limits (the same per-axis speed and acceleration the core brakes with).
  GuardedInbox(MachineCore& core, PartGuard& guard, const MachineProfile& profile);

  void on_setpoint(const Setpoint& sp, MonoTime rx_time) noexcept override;
  void on_command(const Command& cmd, MonoTime rx_time) noexcept override { core_.on_command(cmd, rx_time); }
  void on_peer_alive(bool alive, MonoTime at) noexcept override { core_.on_peer_alive(alive, at); }
  void on_link_quality(const LinkQuality& q) noexcept override { core_.on_link_quality(q); }
  void on_peer_lost(const Origin& participant, MonoTime at) noexcept override { core_.on_peer_lost(participant, at); }

  // The next refusal record, from one thread other than the transport's.
  bool pop_refusal(GuardRefusal& out) noexcept { return log_.try_pop(out); }
  GuardCounts counts() const noexcept;
  PartGuard& guard() noexcept { return guard_; }

  // Where braking from `to` after the step from `from` stops, for a stream
  // of period period_ns (to itself when the period is not a sane one: the
  // core refuses such a setpoint anyway).
  MachinePoint braking_stop(const MachinePoint& from, const MachinePoint& to, std::int64_t period_ns) const noexcept;

 private:
  struct Key {
    Origin origin{};
    std::uint64_t session{0};
    bool operator==(const Key&) const = default;
  };
  struct Slot {
    Key key{};
    MachinePoint last_M{};
    std::uint64_t used{0};  // 0: empty
  };

  Slot* find(const Key& k) noexcept;
  Slot& take_slot(const Key& k) noexcept;
  bool forgotten(const Key& k) const noexcept;
  void refuse(const Setpoint& sp, MonoTime rx, const GuardRefusal& rec) noexcept;

  MachineCore& core_;
  PartGuard& guard_;
  Eigen::Vector3d v_max_mm_s_;
  Eigen::Vector3d a_max_mm_s2_;
  std::array<Slot, kSlots> slots_{};
  std::array<Key, kForgotten> forgotten_{};
  std::size_t forgotten_next_{0};
  std::size_t forgotten_count_{0};
  std::uint64_t clock_{0};
  SpscRing<GuardRefusal> log_{kLogRing};
  std::atomic<std::uint64_t> checked_{0}, passed_{0}, refused_{0}, first_points_{0}, forgotten_refused_{0},
      log_overflow_{0};
};

}  // namespace telemill::machine_site
