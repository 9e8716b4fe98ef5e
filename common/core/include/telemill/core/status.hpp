#pragma once
// Status codes returned by cycle functions. Code that runs in a loop never
// throws: it returns one of these and leaves its outputs where they were when
// the status is not ok. Exceptions are for set-up only.

#include <cstdint>
#include <string_view>

namespace telemill {

enum class Status : std::uint8_t {
  ok = 0,
  non_finite_input,  // NaN or infinity in an input
  bad_period,        // zero, negative or non-finite period
  outside_envelope,  // a point outside the machine's envelope
  infeasible,        // no move satisfies every constraint (the state is kept)
  not_ready,         // called before set-up completed, or on a stopped component
  device_fault,      // a device stopped answering or returned garbage
  timeout,           // a deadline passed
};

constexpr std::string_view to_string(Status s) {
  switch (s) {
    case Status::ok: return "ok";
    case Status::non_finite_input: return "non-finite input";
    case Status::bad_period: return "bad period";
    case Status::outside_envelope: return "outside envelope";
    case Status::infeasible: return "infeasible";
    case Status::not_ready: return "not ready";
    case Status::device_fault: return "device fault";
    case Status::timeout: return "timeout";
  }
  return "unknown";
}

}  // namespace telemill
