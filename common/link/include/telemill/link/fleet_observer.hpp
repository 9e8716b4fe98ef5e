#pragma once
// A read-only view of every machine site on a DDS domain: the newest status
// of each, for consoles and monitors (telemill-ctl list).
//
//   telemill::link::LinkOptions o;        // domain, transport, discovery, security
//   telemill::link::FleetObserver fleet(o);
//   std::this_thread::sleep_for(2s);      // discovery, a secured handshake, a status
//   for (const auto& m : fleet.machines()) ...
//
// It joins one subscriber per partition, each with a status reader, and
// writes nothing, so an observer identity suffices. Secured, the partitions
// are those the identity's grant lets it subscribe to (each telemill/m<id> it
// names): a status is accepted only with the machine id of the partition it
// came in. Unsecured, one subscriber joins every machine's partition through
// the wildcard "telemill/*" and takes each status's own machine id.
// LinkOptions::machine_id is not used. Destroy it before main() returns.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "telemill/core/messages.hpp"
#include "telemill/link/link_options.hpp"

namespace telemill::link {

struct FleetMachine {
  MachineStatus status{};       // the newest received
  std::int64_t received_ns{0};  // when, on this host's steady clock
  std::uint64_t statuses{0};    // received from this machine so far
};

class FleetObserver {
 public:
  // `partitions` empty: as above. Given: exactly these (each must be granted
  // when secured). Throws std::runtime_error / std::invalid_argument naming
  // the bad option, credential or partition.
  explicit FleetObserver(const LinkOptions& options, std::vector<std::string> partitions = {});
  ~FleetObserver();
  FleetObserver(const FleetObserver&) = delete;
  FleetObserver& operator=(const FleetObserver&) = delete;

  // Every machine heard from, by machine id.
  std::vector<FleetMachine> machines() const;
  // The partitions joined.
  const std::vector<std::string>& partitions() const noexcept;
  // Status samples refused (malformed, or a machine id other than its partition's).
  std::uint64_t refused() const noexcept;
  // This participant as a machine's status would name it controller.
  std::uint64_t controller_id() const noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The partitions a FleetObserver built with these options joins by default.
std::vector<std::string> fleet_partitions(const LinkOptions& options);

}  // namespace telemill::link
