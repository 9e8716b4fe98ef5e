#pragma once
// The operator station's end of the link.
//
//   telemill::link::LinkOptions o;            // domain, machine id, QoS file, transport, impairment
//   telemill::link::StationLink link(o, inbox);  // inbox: a telemill::StationInbox that outlives link
//   core.set_setpoint_sink(link); core.set_command_sink(link);
//
// send_setpoint() is lock-free and allocation-free: it copies the setpoint into
// a bounded queue (256 entries) and wakes the link's publisher thread, which
// keeps the redundancy history and writes the DDS sample. If the queue is full
// the setpoint is dropped and counted (setpoints_dropped_local).
// Status, acks and peer liveness arrive on DDS threads through the inbox.
// Destroy the link before main() returns (never from a static destructor).

#include <chrono>
#include <memory>

#include "telemill/core/ports.hpp"
#include "telemill/link/impairment.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/link_quality.hpp"
#include "telemill/link/link_stats.hpp"

namespace telemill::link {

class StationLink final : public SetpointSink, public CommandSink {
 public:
  // Builds every DDS entity; throws std::runtime_error / std::invalid_argument
  // naming the bad option, profile or file.
  StationLink(const LinkOptions& options, StationInbox& inbox);
  ~StationLink() override;
  StationLink(const StationLink&) = delete;
  StationLink& operator=(const StationLink&) = delete;

  void send_setpoint(const Setpoint& sp) noexcept override;
  // Writes the last sample again, unchanged (counted: batches_repeated). A
  // stream's final setpoints have no later sample to carry them in its
  // history, so a station ending a stream repeats its last sample once per
  // period until the machine has played them; the machine site drops what it
  // already has. Lock-free; the publisher thread does the writing.
  void repeat_last_batch() noexcept;
  // Reliable; a command sent while no machine site is matched is lost and
  // counted (commands_unmatched): call wait_for_peer() first.
  void send_command(const Command& cmd) noexcept override;

  bool peer_alive() const noexcept;
  // Blocks until the machine site's heartbeat is alive and the command and
  // setpoint writers are matched, or the timeout passes. Not for a loop.
  bool wait_for_peer(std::chrono::nanoseconds timeout) const;

  LinkStats stats() const noexcept;
  // This station as a machine names its controller (telemill::controller_id).
  std::uint64_t controller_id() const noexcept;
  // The link as measured from the peer's heartbeats (see link_quality.hpp).
  LinkQuality link_quality() const;
  // The impairment layer, when there is one (see LinkOptions::impairment_layer).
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
