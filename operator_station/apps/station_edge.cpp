#include "station_edge.hpp"

#include <cstdio>

#include "telemill/core/virtual_tool.hpp"

namespace telemill {

void WatchedStationInbox::on_status(const MachineStatus& st, MonoTime rx) noexcept {
  state_.store(static_cast<std::uint8_t>(st.state));
  reason_.store(static_cast<std::uint8_t>(st.reason));
  latency_us_.store(static_cast<std::int64_t>(st.playout_latency_s * 1e6));
  steps_lost_.store(st.counters.steps_lost);
  executed_.store(st.counters.executed);
  session_.store(st.session_id);
  last_sequence_.store(st.last_sequence);
  at_rest_.store(st.at_rest);
  statuses_.fetch_add(1);
  if (StationInbox* n = next_.load(std::memory_order_acquire)) n->on_status(st, rx);
}

void WatchedStationInbox::on_ack(const CommandAck& ack, MonoTime rx) noexcept {
  acks_.fetch_add(1);
  if (ack.accepted) acks_ok_.fetch_add(1);
  if (StationInbox* n = next_.load(std::memory_order_acquire)) n->on_ack(ack, rx);
}

void WatchedStationInbox::on_peer_alive(bool alive, MonoTime at) noexcept {
  alive_.store(alive);
  if (!alive) {
    std::int64_t none = -1;
    first_lost_ns_.compare_exchange_strong(none, SteadyClock().now().ns);
  }
  if (StationInbox* n = next_.load(std::memory_order_acquire)) n->on_peer_alive(alive, at);
}

double WatchedStationInbox::first_lost_mono_s() const noexcept {
  const std::int64_t ns = first_lost_ns_.load();
  return ns < 0 ? -1.0 : static_cast<double>(ns) * 1e-9;
}

std::string status_line(double elapsed_s, double total_s, const WatchedStationInbox& in, std::uint32_t tool_flags,
                        bool link_alive) {
  std::string flags;
  if ((tool_flags & kSpeedLimited) != 0) flags += " SPEED";
  if ((tool_flags & kAccelLimited) != 0) flags += " ACCEL";
  if ((tool_flags & kCollision) != 0) flags += " CONTACT";
  if ((tool_flags & kEnvelopeLimited) != 0) flags += " ENVELOPE";
  if ((tool_flags & kBraking) != 0) flags += " BRAKE";
  if ((tool_flags & kHeld) != 0) flags += " HELD";
  if (flags.empty()) flags = " free";
  char buf[256];
  std::snprintf(buf, sizeof buf, "[%6.1f / %.1f s] machine %-10s | playout %4.0f ms | limiter%s | %s", elapsed_s,
                total_s, std::string(to_string(in.machine_state())).c_str(), in.playout_latency_s() * 1e3,
                flags.c_str(), link_alive ? "link OK" : "LINK LOST");
  return buf;
}

}  // namespace telemill
