#pragma once
// The operator station's DDS edge, kept in the executable: an inbox in front
// of the app that remembers what a status line needs (the machine's state,
// playout latency, link state) and when the machine was first seen lost.

#include <atomic>
#include <cstdint>
#include <string>

#include "telemill/core/ports.hpp"

namespace telemill {

class WatchedStationInbox final : public StationInbox {
 public:
  // Attach the app once it exists; messages before that are dropped.
  void attach(StationInbox* next) noexcept { next_.store(next, std::memory_order_release); }

  void on_status(const MachineStatus& st, MonoTime rx) noexcept override;
  void on_ack(const CommandAck& ack, MonoTime rx) noexcept override;
  void on_peer_alive(bool alive, MonoTime at) noexcept override;

  std::uint64_t acks() const noexcept { return acks_.load(); }
  std::uint64_t acks_accepted() const noexcept { return acks_ok_.load(); }
  std::uint64_t statuses() const noexcept { return statuses_.load(); }
  MachineState machine_state() const noexcept { return static_cast<MachineState>(state_.load()); }
  Reason machine_reason() const noexcept { return static_cast<Reason>(reason_.load()); }
  double playout_latency_s() const noexcept { return static_cast<double>(latency_us_.load()) * 1e-6; }
  std::uint64_t steps_lost() const noexcept { return steps_lost_.load(); }
  std::uint64_t executed() const noexcept { return executed_.load(); }
  std::uint64_t session() const noexcept { return session_.load(); }
  std::uint64_t last_sequence() const noexcept { return last_sequence_.load(); }
  bool at_rest() const noexcept { return at_rest_.load(); }
  bool peer_alive() const noexcept { return alive_.load(); }
  // CLOCK_MONOTONIC seconds of the first loss of the machine, or -1.
  double first_lost_mono_s() const noexcept;

 private:
  std::atomic<StationInbox*> next_{nullptr};
  std::atomic<std::uint64_t> acks_{0}, acks_ok_{0}, statuses_{0}, steps_lost_{0}, executed_{0}, session_{0},
      last_sequence_{0};
  std::atomic<bool> at_rest_{false};
  std::atomic<std::uint8_t> state_{0}, reason_{0};
  std::atomic<std::int64_t> latency_us_{0};
  std::atomic<bool> alive_{false};
  std::atomic<std::int64_t> first_lost_ns_{-1};
};

// "[ 12.3 / 60.0 s] machine RUNNING | playout 312 ms | contact speed-limited | link OK"
std::string status_line(double elapsed_s, double total_s, const WatchedStationInbox& in, std::uint32_t tool_flags,
                        bool link_alive);

}  // namespace telemill
