#pragma once
// The playout buffer: accepted setpoints waiting for their playout time.
//
// A stream's latency L is fixed when its first setpoint arrives (at t0 on the
// machine clock): setpoint k plays at  t0 + L + (source_time_k - source_time_0).
// Playout times therefore keep the stream's own cadence, so setpoints that
// arrive in a late burst are still executed one period apart, never faster
// than planned. No clock sync between hosts is needed: only differences of
// source times and of machine times are used.
//
// Fixed-capacity ring inside the object: push/pop never allocate.

#include <array>
#include <cstddef>
#include <cstdint>

#include "telemill/core/frames.hpp"

namespace telemill::machine_site {

struct PlayoutEntry {
  MachinePoint p_M{};
  std::int64_t play_ns{0};  // machine-clock playout time
  std::uint64_t sequence{0};
};

class PlayoutBuffer {
 public:
  static constexpr std::size_t kCapacity = 4096;

  bool push(const PlayoutEntry& e) noexcept {
    if (size_ == kCapacity) return false;
    buf_[(head_ + size_) % kCapacity] = e;
    ++size_;
    return true;
  }
  const PlayoutEntry& front() const noexcept { return buf_[head_]; }
  void pop() noexcept {
    head_ = (head_ + 1) % kCapacity;
    --size_;
  }
  void clear() noexcept {
    head_ = 0;
    size_ = 0;
  }
  bool empty() const noexcept { return size_ == 0; }
  std::size_t size() const noexcept { return size_; }

 private:
  std::array<PlayoutEntry, kCapacity> buf_{};
  std::size_t head_{0};
  std::size_t size_{0};
};

// Chooses a stream's playout latency, once when the stream opens: it stays
// constant while the stream lasts. Fixed mode returns the configured value.
// Auto mode (configured latency < 0) takes the larger of two rules:
// - earlier streams: L = clamp(2 T + 2 * worst_late, 50 ms, 2 s), starting
//   from 0.3 s before any stream has been seen; worst_late is the last
//   stream's, including its setpoints that came after it ended (the one a
//   starved stream waited for among them);
// - the link as measured (link_spread_s >= 0: the spread of the station's
//   one-way heartbeat delay, see telemill/link/link_quality.hpp): a setpoint
//   can be later than the stream's first by up to that spread, so
//   L >= 2 T + 1.5 * spread + 50 ms, up to kMaxLinkLatencyS. A spread from
//   fewer than kSettledHeartbeats heartbeats (the first seconds of a link)
//   has not yet seen the link's tail: it counts 2.5 times instead.
// The link rule only ever raises L: a quiet spell of heartbeats is no proof
// that the host will not stall the next stream.
class PlayoutLatencyChooser {
 public:
  static constexpr double kMaxLinkLatencyS = 30.0;
  static constexpr std::uint64_t kSettledHeartbeats = 200;
  explicit PlayoutLatencyChooser(double configured_s) : configured_s_(configured_s) {}
  bool automatic() const noexcept { return configured_s_ < 0.0; }
  // link_heartbeats: how many heartbeats the spread was measured over.
  double choose(double period_s, double link_spread_s = -1.0,
                std::uint64_t link_heartbeats = kSettledHeartbeats) const noexcept;
  void observe_stream(double worst_late_s) noexcept;
  // A setpoint of the last stream that came after it ended, this late on its
  // schedule: the next stream covers it too.
  void observe_late(double late_s) noexcept;

 private:
  double configured_s_;
  double worst_late_s_{-1.0};
};

}  // namespace telemill::machine_site
