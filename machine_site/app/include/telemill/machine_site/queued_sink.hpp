#pragma once
// A StatusSink that queues status and acknowledgements for another thread
// (the process's logger or a test), through lock-free rings: the servo cycle
// never blocks on whoever reads them. Overflow drops the newest and counts.

#include <atomic>
#include <cstdint>

#include "telemill/core/ports.hpp"
#include "telemill/core/spsc_ring.hpp"

namespace telemill::machine_site {

class QueuedStatusSink final : public StatusSink {
 public:
  void publish_status(const MachineStatus& st) noexcept override {
    if (!status_.try_push(st)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  void publish_ack(const CommandAck& ack) noexcept override {
    if (!acks_.try_push(ack)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  bool pop_status(MachineStatus& out) noexcept { return status_.try_pop(out); }
  bool pop_ack(CommandAck& out) noexcept { return acks_.try_pop(out); }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  SpscRing<MachineStatus> status_{256};
  SpscRing<CommandAck> acks_{256};
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace telemill::machine_site
