#pragma once
// telemill-ctl's command line: what to do, to which machine, over which link.
// Parsing only; no DDS.

#include <chrono>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "telemill/core/frames.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/link/link_options.hpp"

namespace telemill::ctl {

// Bad input, with a message naming what is wrong; exit code 2.
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct ListRequest {
  std::chrono::nanoseconds wait{std::chrono::seconds(3)};
  bool json{false};
};

struct SendRequest {
  std::uint32_t machine_id{0};
  std::string name;  // as typed: enable, home, hold, resume, estop, reset
  CommandType type{CommandType::enable};
  MachinePoint home_p_M{};  // home only
  std::chrono::nanoseconds timeout{std::chrono::seconds(10)};
};

// The names `send` takes, in the order help lists them.
const std::vector<std::string_view>& command_names();
// "hold" -> feed_hold, ...; throws UsageError naming the text and the choices.
CommandType parse_command(std::string_view name);
// A machine id: a whole number 1..4294967295 (0 names no machine).
std::uint32_t parse_machine_id(std::string_view text);
// "X,Y,Z" in mm, machine space: three finite numbers.
MachinePoint parse_point_mm(std::string_view text, std::string_view what);
// Checks what only makes sense together (home needs --at, the others refuse it).
SendRequest make_send_request(std::string_view machine, std::string_view command, const std::string& at,
                              const std::string& timeout);

}  // namespace telemill::ctl
