#pragma once
// What the link is like, measured from the peer's heartbeats, and the two
// thresholds that follow from it (pure logic, no DDS, no clock reads):
//
// - the staleness threshold after which the peer counts as lost: a few
//   times the longest gap between heartbeat arrivals seen lately, never
//   below the configured lease (a clean link keeps its quick detection) and
//   never above the DDS liveliness lease, which stays the hard bound;
// - the spread of the one-way delay (arrival minus the peer's send stamp,
//   less the smallest such difference in the window): how much later than
//   the fastest packet a packet can be. Clocks need not agree: the unknown
//   offset between the hosts cancels in the difference.
//
// The window is the last kWindow heartbeats (51 s at the default 50 ms
// period), so a link that worsens raises both within seconds, and one that
// improves lowers them only after its worst spell has left the window.
// Fixed arrays: note() never allocates; it is called at the heartbeat rate.

#include <array>
#include <cstddef>
#include <cstdint>

#include "telemill/core/messages.hpp"

namespace telemill::link {

using telemill::LinkQuality;

class LinkQualityEstimator {
 public:
  static constexpr std::size_t kWindow = 1024;
  // A gap this many times the longest seen is taken as a loss.
  static constexpr std::int64_t kGapFactor = 3;

  // min_lease_ns: the configured lease (lower bound of the threshold);
  // max_lease_ns: the DDS liveliness lease (upper bound).
  LinkQualityEstimator(std::int64_t min_lease_ns, std::int64_t max_lease_ns) noexcept
      : min_lease_ns_(min_lease_ns), max_lease_ns_(max_lease_ns < min_lease_ns ? min_lease_ns : max_lease_ns) {}

  // A heartbeat arrived at rx_ns (this host's clock), stamped sent_ns by the
  // peer (its clock). A restarted peer starts a new window: its clock offset
  // and its link may differ.
  void note(std::int64_t rx_ns, std::int64_t sent_ns) noexcept;
  void restart() noexcept;

  // True when no heartbeat came for longer than the threshold before now_ns.
  bool stale(std::int64_t now_ns) const noexcept { return have_ && now_ns - last_rx_ns_ > stale_after_ns(); }
  std::int64_t stale_after_ns() const noexcept;
  LinkQuality quality() const noexcept;

 private:
  std::int64_t min_lease_ns_;
  std::int64_t max_lease_ns_;
  std::array<std::int64_t, kWindow> gap_ns_{};
  std::array<std::int64_t, kWindow> offset_ns_{};
  std::size_t n_{0};     // samples in the window
  std::size_t next_{0};  // ring position
  bool have_{false};
  std::int64_t last_rx_ns_{0};
  // Recomputed on every note() from the window (1024 compares at 20 Hz).
  std::int64_t max_gap_ns_{0};
  std::int64_t spread_ns_{0};
};

}  // namespace telemill::link
