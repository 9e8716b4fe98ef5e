#include "dds_edge.hpp"

#include <algorithm>

namespace telemill::machine_site {

nlohmann::json LatencyObserver::json() const {
  std::vector<std::int64_t> v = latency_ns_;
  auto q = [&v](double f) -> double {
    if (v.empty()) return 0.0;
    const auto k = static_cast<std::size_t>(f * static_cast<double>(v.size() - 1) + 0.5);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return static_cast<double>(v[k]) * 1e-6;
  };
  return {{"count", latency_ns_.size()},
          {"not_kept", not_kept_},
          {"recovered", recovered_},
          {"opening", opening_},
          {"future_stamp", future_stamp_},
          {"p50", q(0.5)},
          {"p99", q(0.99)},
          {"max", q(1.0)}};
}

void WatchedInbox::on_peer_alive(bool alive, MonoTime at) noexcept {
  if (!alive) {
    std::int64_t none = -1;
    first_lost_ns_.compare_exchange_strong(none, SteadyClock().now().ns);
  }
  next_.on_peer_alive(alive, at);
}

double WatchedInbox::first_lost_mono_s() const noexcept {
  const std::int64_t ns = first_lost_ns_.load();
  return ns < 0 ? -1.0 : static_cast<double>(ns) * 1e-9;
}

nlohmann::json link_stats_json(const link::LinkStats& s) {
  return {{"batches_received", s.batches_received},
          {"setpoints_delivered", s.setpoints_delivered},
          {"recovered", s.setpoints_recovered},
          {"duplicates", s.setpoints_duplicate},
          {"missing", s.setpoints_missing},
          {"samples_far_ahead", s.samples_far_ahead},
          {"commands_received", s.commands_received},
          {"status_sent", s.status_sent},
          {"status_dropped_local", s.status_dropped_local},
          {"acks_sent", s.acks_sent},
          {"samples_invalid", s.samples_invalid},
          {"samples_wrong_machine", s.samples_wrong_machine},
          {"payloads_refused", s.payloads_refused},
          {"heartbeats_received", s.heartbeats_received},
          {"lost_events", s.peer_lost},
          {"peer_restarts", s.peer_restarts}};
}

}  // namespace telemill::machine_site
