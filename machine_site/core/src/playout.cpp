#include "telemill/machine_site/playout.hpp"

#include <algorithm>

namespace telemill::machine_site {

double PlayoutLatencyChooser::choose(double period_s, double link_spread_s,
                                     std::uint64_t link_heartbeats) const noexcept {
  if (!automatic()) return configured_s_;
  const double from_streams = worst_late_s_ < 0.0 ? 0.3 : std::clamp(2.0 * period_s + 2.0 * worst_late_s_, 0.05, 2.0);
  if (!(link_spread_s >= 0.0)) return from_streams;  // also NaN
  const double factor = link_heartbeats < kSettledHeartbeats ? 2.5 : 1.5;
  const double from_link = std::min(2.0 * period_s + factor * link_spread_s + 0.05, kMaxLinkLatencyS);
  return std::max(from_streams, from_link);
}

void PlayoutLatencyChooser::observe_stream(double worst_late_s) noexcept {
  // Lateness relative to the first setpoint can be negative (the first one
  // was the late one); only positive lateness needs covering.
  worst_late_s_ = std::max(0.0, worst_late_s);
}

void PlayoutLatencyChooser::observe_late(double late_s) noexcept {
  if (late_s > worst_late_s_) worst_late_s_ = late_s;
}

}  // namespace telemill::machine_site
