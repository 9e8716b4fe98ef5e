#pragma once
// The one place where wire types (idl/telemill_link.idl) meet the core value
// types (telemill/core/messages.hpp). When messages.hpp gains a field or a
// Reason, this file, convert.cpp and the IDL are what changes.
//
// to_wire() never fails. from_wire() validates what a peer (or garbage) sent:
// enum ranges, bounded counts, finite numbers, and returns a WireError without
// touching `out` unless the whole message is valid.

#include <cstdint>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

#include "telemill/core/messages.hpp"
#include "telemill_link.h"

namespace telemill::link {

enum class WireError : std::uint8_t {
  none = 0,
  bad_count,       // redundancy count 0 or above the array bound
  bad_enum,        // state / reason / command type out of range
  non_finite,      // NaN or infinity in a number
  bad_period,      // period_ns <= 0
  bad_order,       // sequence numbers in a batch not strictly increasing
  negative_value,  // a value that cannot be negative (rpm, latency, depth...)
  wrong_machine,   // machine_id other than this endpoint's
};
std::string_view to_string(WireError e);

constexpr std::size_t kHistoryMax =
    std::tuple_size_v<std::remove_cvref_t<decltype(std::declval<telemill_idl::SetpointBatch>().history())>>;
constexpr std::size_t kReasonSlots =
    std::tuple_size_v<std::remove_cvref_t<decltype(std::declval<telemill_idl::MachineCountersWire>().rejected())>>;
static_assert(kReasonCount <= kReasonSlots, "raise the rejected[] bound in idl/telemill_link.idl");

// ---- setpoints ----
void to_wire(const Setpoint& sp, std::int64_t write_time_ns, telemill_idl::SetpointPoint& out);
// A point of an already batch-checked sample; the batch supplies machine and session.
WireError from_wire(const telemill_idl::SetpointPoint& in, std::uint32_t machine_id, std::uint64_t session_id,
                    Setpoint& out);
// Checks a whole batch: machine id, count, every point valid, sequences strictly increasing.
WireError check_batch(const telemill_idl::SetpointBatch& b, std::uint32_t expected_machine_id);

// ---- status ----
void to_wire(const MachineStatus& st, telemill_idl::MachineStatusWire& out);
WireError from_wire(const telemill_idl::MachineStatusWire& in, std::uint32_t expected_machine_id, MachineStatus& out);

// ---- commands ----
void to_wire(const Command& c, telemill_idl::CommandWire& out);
WireError from_wire(const telemill_idl::CommandWire& in, std::uint32_t expected_machine_id, Command& out);

void to_wire(const CommandAck& a, telemill_idl::CommandAckWire& out);
WireError from_wire(const telemill_idl::CommandAckWire& in, std::uint32_t expected_machine_id, CommandAck& out);

}  // namespace telemill::link
