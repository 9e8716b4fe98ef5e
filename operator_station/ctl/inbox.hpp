#pragma once
// What telemill-ctl hears from one machine: its newest status and the acks,
// delivered on DDS threads, waited on by the tool's main thread.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include "telemill/core/ports.hpp"

namespace telemill::ctl {

class CtlInbox final : public StationInbox {
 public:
  struct Status {
    MachineStatus status;
    std::uint64_t number{0};  // 1 for the first received, +1 per status
  };
  struct Ack {
    CommandAck ack;
    MonoTime rx_time;
  };

  void on_status(const MachineStatus& st, MonoTime) noexcept override;
  void on_ack(const CommandAck& ack, MonoTime rx_time) noexcept override;
  void on_peer_alive(bool, MonoTime) noexcept override {}

  // The newest status received after the `after`-th, or nothing by the deadline.
  std::optional<Status> wait_status(std::uint64_t after, std::chrono::steady_clock::time_point until) const;
  std::optional<Status> latest_status() const;
  // The ack of this command id (acks of every station's commands arrive here).
  std::optional<Ack> wait_ack(std::uint64_t command_id, std::chrono::steady_clock::time_point until) const;

 private:
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  Status status_{};
  std::vector<Ack> acks_;
};

}  // namespace telemill::ctl
