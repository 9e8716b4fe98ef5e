#pragma once
// The machine site's end of the link.
//
//   telemill::link::LinkOptions o;             // same domain and machine id as the station
//   telemill::link::MachineLink link(o, inbox);   // inbox: a telemill::MachineInbox that outlives link
//   site.set_status_sink(link);
//
// Each setpoint sample carries the station's last N setpoints; the link
// expands it and calls inbox.on_setpoint() once per sequence number of a
// session, in increasing order, never twice. Invalid samples (bad lengths,
// out-of-range enums, non-finite numbers, another machine's id) are counted
// and never reach the inbox. Commands go to inbox.on_command(), the station's
// liveness to inbox.on_peer_alive(). All inbox calls come from DDS threads.
//
// publish_status() and publish_ack() are lock-free and allocation-free (bounded
// queues, 16 statuses / 64 acks, drained by the link's publisher thread);
// overflow is counted. Destroy the link before main() returns.

#include <chrono>
#include <cstdint>
#include <memory>

#include "telemill/core/ports.hpp"
#include "telemill/link/impairment.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/link_quality.hpp"
#include "telemill/link/link_stats.hpp"

namespace telemill::link {

// One setpoint as the link received it, with same-host time stamps
// (CLOCK_MONOTONIC of both processes) for latency measurement.
struct SetpointReceipt {
  std::uint64_t session_id{0};
  std::uint64_t sequence{0};
  std::int64_t write_time_ns{0};  // station: when send_setpoint() was called
  std::int64_t rx_time_ns{0};     // machine: when the sample was taken from DDS
  bool recovered{false};          // delivered from the history of a later sample
  bool opened{false};             // in the sample that opened its writer's session at this machine
};

class SetpointObserver {
 public:
  virtual ~SetpointObserver() = default;
  // Called on the DDS thread just before inbox.on_setpoint(); keep it short.
  virtual void on_setpoint_receipt(const SetpointReceipt& r) noexcept = 0;
};

class MachineLink final : public StatusSink {
 public:
  MachineLink(const LinkOptions& options, MachineInbox& inbox, SetpointObserver* observer = nullptr);
  ~MachineLink() override;
  MachineLink(const MachineLink&) = delete;
  MachineLink& operator=(const MachineLink&) = delete;

  void publish_status(const MachineStatus& st) noexcept override;
  void publish_ack(const CommandAck& ack) noexcept override;

  bool peer_alive() const noexcept;
  bool wait_for_peer(std::chrono::nanoseconds timeout) const;

  LinkStats stats() const noexcept;
  // The link as measured from the peer's heartbeats (see link_quality.hpp).
  LinkQuality link_quality() const;
  bool has_impairment_layer() const noexcept;
  void set_partitioned(bool on) noexcept;
  ImpairmentStats impairment_stats() const;
  // Heartbeat round trip to the peer and back, on this host's clock alone.
  RoundTripStats round_trip() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace telemill::link
