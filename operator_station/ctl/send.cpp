#include "send.hpp"

#include <algorithm>
#include <chrono>
#include <random>

#include "inbox.hpp"
#include "telemill/core/clock.hpp"
#include "telemill/link/station_link.hpp"

namespace telemill::ctl {

namespace {

using Clock = std::chrono::steady_clock;

// Acks of every station's commands reach every station of the machine: a
// random id keeps this tool's ack apart from a station's 1, 2, 3...
std::uint64_t fresh_command_id() {
  std::random_device rd;
  std::uint64_t id = 0;
  while (id == 0) id = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  return id;
}

// Commands that make their sender the controller of a free machine
// (machine_core.cpp, handle_command).
bool binds_control(CommandType t) {
  return t != CommandType::estop && t != CommandType::feed_hold && t != CommandType::release_control;
}

}  // namespace

SendOutcome send_command(link::LinkOptions options, const SendRequest& request) {
  options.machine_id = request.machine_id;
  if (options.participant_name.empty())
    options.participant_name = "telemill-ctl-m" + std::to_string(request.machine_id);
  CtlInbox inbox;
  link::StationLink link(options, inbox);
  SendOutcome out;
  out.own_controller_id = link.controller_id();
  const auto start = Clock::now();
  const auto until = start + request.timeout;
  if (!link.wait_for_peer(request.timeout)) {
    out.kind = SendOutcome::Kind::no_machine;
    out.waited_s = std::chrono::duration<double>(Clock::now() - start).count();
    return out;
  }
  // The state before, and the owner a refusal would name.
  std::uint64_t seen = 0;
  if (auto s = inbox.wait_status(0, until)) {
    out.before = s->status;
    seen = s->number;
  }

  Command c;
  c.machine_id = request.machine_id;
  c.command_id = fresh_command_id();
  c.type = request.type;
  c.p_M = request.home_p_M;
  const MonoTime sent{SteadyClock().now().ns};
  link.send_command(c);
  const auto ack = inbox.wait_ack(c.command_id, until);
  if (!ack) {
    out.kind = SendOutcome::Kind::no_ack;
    out.waited_s = std::chrono::duration<double>(Clock::now() - start).count();
    if (auto s = inbox.latest_status()) out.after = s->status;
    return out;
  }
  out.ack = ack->ack;
  out.ack_round_trip_ms = static_cast<double>(ack->rx_time.ns - sent.ns) * 1e-6;
  out.kind = ack->ack.accepted ? SendOutcome::Kind::accepted : SendOutcome::Kind::refused;
  // A status sent after the ack: statuses and acks travel apart, so wait for
  // one that names the state the ack left (a status comes every 20 ms; a
  // state that changed again meanwhile must not hold the tool up long).
  const auto status_until = std::min(until, Clock::now() + std::chrono::seconds(2));
  for (auto s = inbox.wait_status(seen, status_until); s; s = inbox.wait_status(seen, status_until)) {
    seen = s->number;
    out.after = s->status;
    if (s->status.state == ack->ack.state_after) break;
  }
  // A one-shot tool must not keep the machine: what it took by commanding a
  // free machine it hands back at once, so the next station (or the next
  // run of this tool, a new participant) is not refused.
  if (out.kind == SendOutcome::Kind::accepted && binds_control(request.type) && out.after &&
      out.after->controller_id == out.own_controller_id) {
    Command r;
    r.machine_id = request.machine_id;
    r.command_id = fresh_command_id();
    r.type = CommandType::release_control;
    link.send_command(r);
    const auto rack = inbox.wait_ack(r.command_id, Clock::now() + request.timeout);
    out.released_control = rack && rack->ack.accepted;
    if (out.released_control) {
      const auto released_until = std::min(until, Clock::now() + std::chrono::seconds(2));
      for (auto s = inbox.wait_status(seen, released_until); s; s = inbox.wait_status(seen, released_until)) {
        seen = s->number;
        out.after = s->status;
        if (s->status.controller_id != out.own_controller_id) break;
      }
    }
  }
  return out;
}

}  // namespace telemill::ctl
