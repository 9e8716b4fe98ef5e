#include "list.hpp"

#include <thread>

#include "telemill/core/clock.hpp"

namespace telemill::ctl {

Listing list_machines(const link::LinkOptions& options, const ListRequest& request) {
  link::LinkOptions o = options;
  if (o.participant_name.empty()) o.participant_name = "telemill-ctl";
  link::FleetObserver fleet(o);
  // Discovery, a secured handshake (sometimes retried after whole seconds)
  // and a status (50 Hz) must all fit in the wait.
  std::this_thread::sleep_for(request.wait);
  Listing l;
  l.machines = fleet.machines();
  l.partitions = fleet.partitions();
  l.own_controller_id = fleet.controller_id();
  l.refused = fleet.refused();
  l.listed_at_ns = SteadyClock().now().ns;
  return l;
}

}  // namespace telemill::ctl
