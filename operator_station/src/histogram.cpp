#include "telemill/operator_station/histogram.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace telemill {

DurationHistogram::DurationHistogram(std::int64_t bin_ns, std::size_t bins) : bin_ns_(bin_ns) {
  if (bin_ns <= 0 || bins == 0) throw std::invalid_argument("DurationHistogram: bin_ns and bins must be > 0");
  bins_.assign(bins + 1, 0);
}

void DurationHistogram::add(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;  // lateness is never negative; an early wake counts as on time
  const auto idx = static_cast<std::size_t>(ns / bin_ns_);
  bins_[std::min(idx, bins_.size() - 1)] += 1;
  if (count_ == 0 || ns > max_ns_) max_ns_ = ns;
  if (count_ == 0 || ns < min_ns_) min_ns_ = ns;
  ++count_;
  sum_ns_ += static_cast<double>(ns);
}

void DurationHistogram::reset() noexcept {
  std::fill(bins_.begin(), bins_.end(), 0);
  count_ = 0;
  max_ns_ = 0;
  min_ns_ = 0;
  sum_ns_ = 0.0;
}

double DurationHistogram::mean_ns() const noexcept {
  return count_ == 0 ? 0.0 : sum_ns_ / static_cast<double>(count_);
}

std::int64_t DurationHistogram::quantile_ns(double q) const noexcept {
  if (count_ == 0) return 0;
  if (q >= 1.0) return max_ns_;
  q = std::max(q, 0.0);
  // Rank of the q-quantile (nearest-rank definition), 1-based.
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  rank = std::max<std::uint64_t>(rank, 1);
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= rank) {
      if (i + 1 == bins_.size()) return max_ns_;  // overflow bin
      return std::min(static_cast<std::int64_t>(i + 1) * bin_ns_, max_ns_);
    }
  }
  return max_ns_;
}

}  // namespace telemill
