#pragma once
// An operator station's connection to a group of machines, from one DDS
// participant: for each machine it keeps what StationLink keeps to see and
// watch a machine (status and ack readers, the station heartbeat it writes,
// the machine heartbeat it watches), each in that machine's own partition, but
// no setpoint or command writer: it drives none of them. This is what a
// workshop's station holds for the machines it is responsible for; one
// StationLink per machine would cost a participant each.
//
//   telemill::link::LinkOptions o;   // domain, transport, discovery; machine_id is not used
//   telemill::link::FleetStation fleet(o, {1, 6, 11});
//   if (fleet.connected()) ...       // every machine alive, matched and heard from
//
// Counters are atomics written by DDS threads; reading them never blocks.
// Unsecured only: a secured fleet station has not been tested, so security
// settings are refused.

#include <cstdint>
#include <memory>
#include <vector>

#include "telemill/link/link_options.hpp"

namespace telemill::link {

struct FleetMachineView {
  std::uint32_t machine_id{0};
  bool peer_alive{false};              // the machine's heartbeat, by the link's own liveliness rule
  int status_writers_matched{0};       // the machine's status writers this station's reader matched
  std::uint64_t statuses_received{0};  // valid statuses taken
  std::uint64_t statuses_refused{0};   // invalid or another machine's id
  std::int64_t first_status_ns{0};     // CLOCK_MONOTONIC of the first valid status, 0 before
};

class FleetStation {
 public:
  // Throws std::invalid_argument for an empty or repeated machine id list, or
  // security settings; std::runtime_error when DDS refuses an entity.
  FleetStation(const LinkOptions& options, const std::vector<std::uint32_t>& machine_ids);
  ~FleetStation();
  FleetStation(const FleetStation&) = delete;
  FleetStation& operator=(const FleetStation&) = delete;

  std::size_t size() const noexcept;
  FleetMachineView machine(std::size_t i) const noexcept;
  // Every machine: heartbeat alive, its status writer matched, a status received.
  bool connected() const noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace telemill::link
