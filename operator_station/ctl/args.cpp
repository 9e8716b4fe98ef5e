#include "args.hpp"

#include <charconv>
#include <cmath>

#include "telemill/link/parse.hpp"

namespace telemill::ctl {

namespace {

struct Named {
  std::string_view name;
  CommandType type;
};
// hold is the machine's feed hold; estop its e-stop.
constexpr Named kCommands[] = {
    {"enable", CommandType::enable}, {"home", CommandType::home},   {"hold", CommandType::feed_hold},
    {"resume", CommandType::resume}, {"estop", CommandType::estop}, {"reset", CommandType::reset},
};

std::string choices() {
  std::string s;
  for (const auto& c : kCommands) s += (s.empty() ? "" : ", ") + std::string(c.name);
  return s;
}

}  // namespace

const std::vector<std::string_view>& command_names() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> v;
    for (const auto& c : kCommands) v.push_back(c.name);
    return v;
  }();
  return names;
}

CommandType parse_command(std::string_view name) {
  for (const auto& c : kCommands) {
    if (c.name == name) return c.type;
  }
  throw UsageError("unknown command '" + std::string(name) + "': expected one of " + choices());
}

std::uint32_t parse_machine_id(std::string_view text) {
  std::uint32_t id = 0;
  const char* b = text.data();
  const char* e = text.data() + text.size();
  const auto r = std::from_chars(b, e, id);
  if (text.empty() || r.ec != std::errc() || r.ptr != e || id == 0) {
    throw UsageError("machine id '" + std::string(text) + "': expected a whole number 1..4294967295 (the id " +
                     "machine_site --machine-id runs with, as telemill-ctl list shows it)");
  }
  return id;
}

MachinePoint parse_point_mm(std::string_view text, std::string_view what) {
  double v[3]{};
  std::size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t end = i < 2 ? text.find(',', pos) : text.size();
    const std::string_view part = text.substr(pos, end == std::string_view::npos ? std::string_view::npos : end - pos);
    const char* b = part.data();
    const char* e = part.data() + part.size();
    const auto r = std::from_chars(b, e, v[i]);
    if (end == std::string_view::npos || part.empty() || r.ec != std::errc() || r.ptr != e || !std::isfinite(v[i])) {
      throw UsageError(std::string(what) + " '" + std::string(text) +
                       "': expected three numbers X,Y,Z in mm, machine space, e.g. 40,20,20");
    }
    pos = end + 1;
  }
  return MachinePoint(v[0], v[1], v[2]);
}

SendRequest make_send_request(std::string_view machine, std::string_view command, const std::string& at,
                              const std::string& timeout) {
  SendRequest r;
  r.machine_id = parse_machine_id(machine);
  r.name = std::string(command);
  r.type = parse_command(command);
  if (r.type == CommandType::home) {
    if (at.empty()) {
      throw UsageError(
          "home needs the position the machine is at, in mm, machine space: --at X,Y,Z (the machine "
          "zeroes there; a wrong position moves the part's frame)");
    }
    r.home_p_M = parse_point_mm(at, "--at");
  } else if (!at.empty()) {
    throw UsageError("--at is for home only, not for " + r.name);
  }
  try {
    r.timeout = link::parse_duration(timeout, "--timeout");
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (r.timeout.count() <= 0) throw UsageError("--timeout '" + timeout + "': must be longer than zero");
  return r;
}

}  // namespace telemill::ctl
