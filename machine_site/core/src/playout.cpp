#include "telemill/machine_site/playout.hpp"

#include <algorithm>

namespace telemill::machine_site {

double PlayoutLatencyChooser::choose(double period_s) const noexcept {
  if (!automatic()) return configured_s_;
  if (worst_late_s_ < 0.0) return 0.3;
  return std::clamp(2.0 * period_s + 2.0 * worst_late_s_, 0.05, 2.0);
}

void PlayoutLatencyChooser::observe_stream(double worst_late_s) noexcept {
  // Lateness relative to the first setpoint can be negative (the first one
  // was the late one); only positive lateness needs covering.
  worst_late_s_ = std::max(0.0, worst_late_s);
}

}  // namespace telemill::machine_site
