#pragma once
// A deterministic delayed link for lock-step runs: what one side sends is
// delivered to the other when simulated time reaches send time + delay, in
// the order it was sent. It is the in-process stand-in for DDS in tests that
// must be bit-for-bit reproducible (a 20-minute one-way delay runs in
// seconds). Not for a real-time loop: it allocates as its queues grow.

#include <cstdint>
#include <deque>
#include <variant>

#include "telemill/core/clock.hpp"
#include "telemill/core/ports.hpp"

namespace telemill::testing {

class SimLink final : public SetpointSink, public CommandSink, public StatusSink {
 public:
  SimLink(const Clock& clock, Nanos one_way_delay) : clock_(clock), delay_(one_way_delay) {}

  void connect(MachineInbox* machine, StationInbox* station) {
    machine_ = machine;
    station_ = station;
  }

  // Setpoints sent in [from, from + length) are lost (an outage of the
  // station-to-machine direction; status still flows).
  void drop_setpoints(MonoTime from, Nanos length) {
    drop_from_ = from;
    drop_until_ = from + length;
  }

  // Operator station -> machine site.
  void send_setpoint(const Setpoint& sp) noexcept override {
    ++setpoints_sent_;
    const MonoTime now = clock_.now();
    if (now >= drop_from_ && now < drop_until_) {
      ++setpoints_dropped_;
      return;
    }
    to_machine_.push_back({now + delay_, sp});
  }
  void send_command(const Command& cmd) noexcept override { to_machine_.push_back({clock_.now() + delay_, cmd}); }

  // Machine site -> operator station.
  void publish_status(const MachineStatus& st) noexcept override { to_station_.push_back({clock_.now() + delay_, st}); }
  void publish_ack(const CommandAck& ack) noexcept override { to_station_.push_back({clock_.now() + delay_, ack}); }

  // Delivers everything due at or before `now`, each stamped with its due time.
  void deliver_due(MonoTime now) {
    while (!to_machine_.empty() && to_machine_.front().due <= now) {
      const auto m = to_machine_.front();
      to_machine_.pop_front();
      if (machine_ == nullptr) continue;
      if (const auto* sp = std::get_if<Setpoint>(&m.msg)) {
        machine_->on_setpoint(*sp, m.due);
      } else {
        machine_->on_command(std::get<Command>(m.msg), m.due);
      }
    }
    while (!to_station_.empty() && to_station_.front().due <= now) {
      const auto m = to_station_.front();
      to_station_.pop_front();
      if (station_ == nullptr) continue;
      if (const auto* st = std::get_if<MachineStatus>(&m.msg)) {
        station_->on_status(*st, m.due);
      } else {
        station_->on_ack(std::get<CommandAck>(m.msg), m.due);
      }
    }
  }

  std::uint64_t setpoints_sent() const { return setpoints_sent_; }
  std::uint64_t setpoints_dropped() const { return setpoints_dropped_; }
  std::size_t in_flight() const { return to_machine_.size() + to_station_.size(); }

 private:
  template <typename... Ts>
  struct Timed {
    MonoTime due;
    std::variant<Ts...> msg;
  };
  const Clock& clock_;
  Nanos delay_;
  MachineInbox* machine_{nullptr};
  StationInbox* station_{nullptr};
  std::deque<Timed<Setpoint, Command>> to_machine_;
  std::deque<Timed<MachineStatus, CommandAck>> to_station_;
  std::uint64_t setpoints_sent_{0};
  std::uint64_t setpoints_dropped_{0};
  MonoTime drop_from_{INT64_MAX};
  MonoTime drop_until_{INT64_MAX};
};

}  // namespace telemill::testing
