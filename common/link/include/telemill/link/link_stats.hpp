#pragma once
// Counters of one endpoint, readable from any thread at any time.

#include <atomic>
#include <cstdint>

namespace telemill::link {

// A plain copy of the counters (what stats() returns).
struct LinkStats {
  // station side
  std::uint64_t setpoints_sent{0};           // handed to DDS in a sample
  std::uint64_t setpoints_dropped_local{0};  // send_setpoint found the hand-off queue full
  std::uint64_t setpoints_refused_local{0};  // send_setpoint got another machine's setpoint
  std::uint64_t commands_refused_local{0};   // send_command got another machine's command
  std::uint64_t batches_repeated{0};         // the last sample written again (repeat_last_batch)
  std::uint64_t commands_sent{0};
  std::uint64_t commands_unmatched{0};  // sent while no machine site was matched (lost)
  std::uint64_t status_received{0};
  std::uint64_t acks_received{0};
  // machine side
  std::uint64_t batches_received{0};
  std::uint64_t setpoints_delivered{0};  // handed to the inbox (in order, no duplicate)
  std::uint64_t setpoints_recovered{0};  // of which came from the redundancy history
  std::uint64_t setpoints_duplicate{0};  // seen again in a later sample, not re-delivered
  std::uint64_t setpoints_missing{0};    // sequence numbers skipped (lost beyond N-1)
  std::uint64_t samples_far_ahead{0};    // a sequence jump no history could cover: refused whole
  std::uint64_t status_sent{0};
  std::uint64_t status_dropped_local{0};
  std::uint64_t acks_sent{0};
  std::uint64_t acks_dropped_local{0};
  std::uint64_t commands_received{0};
  // both
  std::uint64_t samples_invalid{0};        // decoded but failed validation (never delivered)
  std::uint64_t samples_wrong_machine{0};  // another machine's id (never delivered)
  std::uint64_t payloads_refused{0};       // could not be decoded at all
  std::uint64_t heartbeats_sent{0};
  std::uint64_t heartbeats_received{0};
  std::uint64_t heartbeat_deadline_missed{0};  // reader side: a peer's heartbeat was late
  std::uint64_t peer_lost{0};                  // alive -> lost transitions reported
  std::uint64_t peer_stale{0};                 // of which: heartbeats stopped beyond the link's own gaps
  std::uint64_t peer_restarts{0};              // heartbeat incarnation changed
};

// Round trip of the heartbeat ping (one side's heartbeat echoed in the
// peer's next one, the peer's holding time subtracted): differences of this
// side's own clock only, so the two hosts' clocks need not agree. Includes
// the injected impairment of both directions.
struct RoundTripStats {
  std::uint64_t count{0};  // echoes measured (the window keeps the last 8192)
  double p50_ms{0}, p99_ms{0}, min_ms{0}, max_ms{0};
};

// The live counters behind LinkStats.
struct LinkCounters {
  std::atomic<std::uint64_t> setpoints_sent{0}, setpoints_dropped_local{0}, setpoints_refused_local{0},
      commands_refused_local{0}, batches_repeated{0}, commands_sent{0}, commands_unmatched{0}, status_received{0},
      acks_received{0}, batches_received{0}, setpoints_delivered{0}, setpoints_recovered{0}, setpoints_duplicate{0},
      setpoints_missing{0}, samples_far_ahead{0}, status_sent{0}, status_dropped_local{0}, acks_sent{0},
      acks_dropped_local{0}, commands_received{0}, samples_invalid{0}, samples_wrong_machine{0}, heartbeats_sent{0},
      heartbeats_received{0}, heartbeat_deadline_missed{0}, peer_lost{0}, peer_stale{0}, peer_restarts{0};

  // Saturating: a counter fed by what a peer sends stops at the maximum
  // rather than wrapping to a small number.
  static void inc(std::atomic<std::uint64_t>& c, std::uint64_t n = 1) noexcept {
    std::uint64_t cur = c.load(std::memory_order_relaxed);
    std::uint64_t next = 0;
    do {
      next = n > UINT64_MAX - cur ? UINT64_MAX : cur + n;
    } while (!c.compare_exchange_weak(cur, next, std::memory_order_relaxed));
  }
  LinkStats snapshot(std::uint64_t payloads_refused) const noexcept;
};

}  // namespace telemill::link
