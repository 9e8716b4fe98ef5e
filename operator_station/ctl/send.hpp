#pragma once
// `telemill-ctl send`: one command to one machine, and its ack.

#include <cstdint>
#include <optional>

#include "args.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/link/link_options.hpp"

namespace telemill::ctl {

struct SendOutcome {
  enum class Kind { accepted, refused, no_machine, no_ack };
  Kind kind{Kind::no_machine};
  CommandAck ack{};
  // From writing the command to its ack, on this host's clock alone.
  double ack_round_trip_ms{0.0};
  // The machine as it reported itself just before the command, and after the
  // ack (absent when no status came in time).
  std::optional<MachineStatus> before, after;
  // This tool as the machine names its controller.
  std::uint64_t own_controller_id{0};
  // The command made this tool the controller of a free machine, and the
  // tool handed control back before leaving (release_control, acked).
  bool released_control{false};
  double waited_s{0.0};  // how long it waited for the machine or the ack, when neither came
};

// Builds a station endpoint for request.machine_id (throws naming a bad
// option or credential: an observer identity may not write commands),
// waits for the machine, sends, waits for the ack.
SendOutcome send_command(link::LinkOptions options, const SendRequest& request);

}  // namespace telemill::ctl
