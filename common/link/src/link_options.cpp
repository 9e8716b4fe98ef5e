#include "telemill/link/link_options.hpp"

#include <charconv>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "telemill/link/link_stats.hpp"

namespace telemill::link {

TransportKind parse_transport(std::string_view text) {
  if (text == "udp") return TransportKind::udp;
  if (text == "shm") return TransportKind::shm;
  throw std::invalid_argument("link: transport = '" + std::string(text) + "': expected udp or shm");
}

std::string_view to_string(TransportKind t) {
  return t == TransportKind::shm ? "shm" : "udp";
}

// ---- discovery beyond one LAN ----
namespace {

std::string bad(std::string_view what, std::string_view text, const char* why) {
  return std::string(what) + " = '" + std::string(text) + "': " + why;
}

// One decimal number in [lo, hi] filling all of `text`, no sign, no spaces.
bool whole_number(std::string_view text, unsigned lo, unsigned hi, unsigned& out) {
  if (text.empty() || text.size() > 5) return false;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
  }
  const auto r = std::from_chars(text.data(), text.data() + text.size(), out);
  return r.ec == std::errc() && r.ptr == text.data() + text.size() && out >= lo && out <= hi;
}

}  // namespace

std::string PeerLocator::address_text() const {
  return std::to_string(address[0]) + "." + std::to_string(address[1]) + "." + std::to_string(address[2]) + "." +
         std::to_string(address[3]);
}

PeerLocator parse_ipv4(std::string_view text, std::string_view what) {
  PeerLocator p;
  std::string_view rest = text;
  for (int i = 0; i < 4; ++i) {
    const auto dot = rest.find('.');
    const std::string_view part = i < 3 ? rest.substr(0, dot) : rest;
    if ((i < 3 && dot == std::string_view::npos) || (part.size() > 1 && part.front() == '0')) {
      throw std::invalid_argument(bad(what, text, "expected an IPv4 address such as 10.231.1.2"));
    }
    unsigned v = 0;
    if (!whole_number(part, 0, 255, v)) {
      throw std::invalid_argument(bad(what, text, "expected an IPv4 address such as 10.231.1.2 (four numbers 0..255)"));
    }
    p.address[i] = static_cast<std::uint8_t>(v);
    if (i < 3) rest.remove_prefix(dot + 1);
  }
  return p;
}

PeerLocator parse_peer(std::string_view text, std::string_view what) {
  if (text.empty()) throw std::invalid_argument(std::string(what) + ": empty; expected ADDR or ADDR:PORT");
  const auto colon = text.find(':');
  PeerLocator p = parse_ipv4(text.substr(0, colon), what);
  if (colon != std::string_view::npos) {
    unsigned port = 0;
    if (!whole_number(text.substr(colon + 1), 1, 65535, port)) {
      throw std::invalid_argument(bad(what, text, "the port after ':' must be a number in 1..65535"));
    }
    p.port = static_cast<std::uint16_t>(port);
  }
  const bool any = p.address[0] == 0 && p.address[1] == 0 && p.address[2] == 0 && p.address[3] == 0;
  if (any || p.address[0] >= 224) {
    throw std::invalid_argument(
        bad(what, text, "a peer must be a unicast address (not 0.0.0.0, multicast or broadcast)"));
  }
  return p;
}

void LinkOptions::validate() const {
  // Fast DDS maps the domain id to UDP ports; beyond 232 they overflow.
  if (domain_id < 0 || domain_id > 232) {
    throw std::invalid_argument("link: domain_id = " + std::to_string(domain_id) + ": must lie in [0, 232]");
  }
  if (setpoint_history < 1 || setpoint_history > 16) {
    throw std::invalid_argument("link: setpoint_history = " + std::to_string(setpoint_history) +
                                ": must lie in [1, 16]");
  }
  if (heartbeat_period < std::chrono::milliseconds(1) || heartbeat_period > std::chrono::seconds(10)) {
    throw std::invalid_argument("link: heartbeat_period must lie in [1 ms, 10 s]");
  }
  if (peer_lease < 3 * heartbeat_period) {
    throw std::invalid_argument("link: peer_lease must be at least three heartbeat periods");
  }
  impairment.validate();
  // ---- discovery beyond one LAN ----
  for (const auto& peer : peers) parse_peer(peer, "link: peer");
  if (!bind_address.empty()) parse_ipv4(bind_address, "link: bind address");
  if (transport == TransportKind::shm && (!peers.empty() || !multicast || !bind_address.empty())) {
    throw std::invalid_argument(
        "link: peers, no-multicast and a bind address are UDP settings; transport = shm reaches only this host");
  }
  if (insecure && security.requested()) {
    throw std::invalid_argument("link: --insecure together with security settings (--security/--identity): choose one");
  }
  if (security.requested() && security.identity.empty() && security.certificate.empty()) {
    throw std::invalid_argument("link: security needs the identity to use (--identity NAME)");
  }
}

// ---- security ----
void require_security_choice(const LinkOptions& o) {
  if (o.secured() || o.insecure) return;
  throw std::invalid_argument(
      "the DDS link needs --security DIR --identity NAME (credentials made by `deploy/telemill pki init DIR` and "
      "`deploy/telemill pki add DIR --role station|machine --name NAME --machines ID`), or --insecure to run "
      "without authentication or encryption (then anyone who reaches the DDS domain can drive the machine)");
}

std::string describe_security(const LinkOptions& o) {
  if (!o.secured()) {
    return "INSECURE: no authentication, no access control, no encryption (anyone on the domain can drive it)";
  }
  const std::string who = !o.security.identity.empty() ? o.security.identity : o.security.certificate;
  return "secured (DDS Security: PKI-DH, permissions, AES-GCM), identity '" + who + "'" +
         (o.security.dir.empty() ? std::string() : " from " + o.security.dir);
}

std::string default_qos_file() {
  return std::string(TELEMILL_QOS_DIR) + "/telemill_link.xml";
}

std::string resolve_qos_file(const LinkOptions& o) {
  if (!o.qos_file.empty()) return o.qos_file;
  if (const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE"); env != nullptr && *env != '\0') return env;
  return default_qos_file();
}

LinkStats LinkCounters::snapshot(std::uint64_t payloads_refused) const noexcept {
  auto g = [](const std::atomic<std::uint64_t>& a) { return a.load(std::memory_order_relaxed); };
  LinkStats s;
  s.setpoints_sent = g(setpoints_sent);
  s.setpoints_dropped_local = g(setpoints_dropped_local);
  s.setpoints_refused_local = g(setpoints_refused_local);
  s.commands_refused_local = g(commands_refused_local);
  s.batches_repeated = g(batches_repeated);
  s.commands_sent = g(commands_sent);
  s.commands_unmatched = g(commands_unmatched);
  s.status_received = g(status_received);
  s.acks_received = g(acks_received);
  s.batches_received = g(batches_received);
  s.setpoints_delivered = g(setpoints_delivered);
  s.setpoints_recovered = g(setpoints_recovered);
  s.setpoints_duplicate = g(setpoints_duplicate);
  s.setpoints_missing = g(setpoints_missing);
  s.samples_far_ahead = g(samples_far_ahead);
  s.status_sent = g(status_sent);
  s.status_dropped_local = g(status_dropped_local);
  s.acks_sent = g(acks_sent);
  s.acks_dropped_local = g(acks_dropped_local);
  s.commands_received = g(commands_received);
  s.samples_invalid = g(samples_invalid);
  s.samples_wrong_machine = g(samples_wrong_machine);
  s.payloads_refused = payloads_refused;
  s.heartbeats_sent = g(heartbeats_sent);
  s.heartbeats_received = g(heartbeats_received);
  s.heartbeat_deadline_missed = g(heartbeat_deadline_missed);
  s.peer_lost = g(peer_lost);
  s.peer_stale = g(peer_stale);
  s.peer_restarts = g(peer_restarts);
  return s;
}

}  // namespace telemill::link
