#include "telemill/link/link_quality.hpp"

#include <algorithm>

namespace telemill::link {

void LinkQualityEstimator::note(std::int64_t rx_ns, std::int64_t sent_ns) noexcept {
  const std::int64_t gap = have_ ? rx_ns - last_rx_ns_ : 0;
  // A gap longer than the threshold in force was a loss, already reported:
  // it says nothing about the jitter of a working link and would only slow
  // the next detection.
  const bool was_loss = have_ && gap > stale_after_ns();
  last_rx_ns_ = have_ ? std::max(last_rx_ns_, rx_ns) : rx_ns;
  have_ = true;
  if (was_loss) return;
  gap_ns_[next_] = std::max<std::int64_t>(gap, 0);
  offset_ns_[next_] = rx_ns - sent_ns;
  next_ = (next_ + 1) % kWindow;
  if (n_ < kWindow) ++n_;
  std::int64_t max_gap = 0;
  std::int64_t lo = offset_ns_[0];
  std::int64_t hi = offset_ns_[0];
  for (std::size_t i = 0; i < n_; ++i) {
    max_gap = std::max(max_gap, gap_ns_[i]);
    lo = std::min(lo, offset_ns_[i]);
    hi = std::max(hi, offset_ns_[i]);
  }
  max_gap_ns_ = max_gap;
  spread_ns_ = hi - lo;
}

void LinkQualityEstimator::restart() noexcept {
  n_ = 0;
  next_ = 0;
  have_ = false;
  max_gap_ns_ = 0;
  spread_ns_ = 0;
}

std::int64_t LinkQualityEstimator::stale_after_ns() const noexcept {
  return std::clamp(kGapFactor * max_gap_ns_, min_lease_ns_, max_lease_ns_);
}

LinkQuality LinkQualityEstimator::quality() const noexcept {
  LinkQuality q;
  q.heartbeats = n_;
  q.max_gap_ns = max_gap_ns_;
  q.delay_spread_ns = spread_ns_;
  q.stale_after_ns = stale_after_ns();
  return q;
}

}  // namespace telemill::link
