#pragma once
// `telemill-ctl list`: every machine site heard on the domain.

#include <cstdint>
#include <string>
#include <vector>

#include "args.hpp"
#include "telemill/link/fleet_observer.hpp"
#include "telemill/link/link_options.hpp"

namespace telemill::ctl {

struct Listing {
  std::vector<link::FleetMachine> machines;  // by machine id
  std::vector<std::string> partitions;       // what the tool joined
  std::uint64_t own_controller_id{0};
  std::uint64_t refused{0};      // malformed statuses, or another partition's machine id
  std::int64_t listed_at_ns{0};  // steady clock, when the listing was taken
};

// Joins the domain read-only (an observer identity suffices), listens for
// request.wait, and returns what it heard. Throws naming a bad option or credential.
Listing list_machines(const link::LinkOptions& options, const ListRequest& request);

}  // namespace telemill::ctl
