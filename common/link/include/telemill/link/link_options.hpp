#pragma once
// Options shared by both endpoints of the link. Validated once when an
// endpoint is built (throws std::invalid_argument naming the bad field).

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "telemill/link/impairment.hpp"
#include "telemill/link/security.hpp"

namespace telemill::link {

enum class TransportKind : std::uint8_t {
  udp,  // UDPv4 (loopback or LAN); what a real deployment uses
  shm,  // Fast DDS shared memory: both processes on one host
};
TransportKind parse_transport(std::string_view text);  // "udp" | "shm"
std::string_view to_string(TransportKind t);

// ---- discovery beyond one LAN ----
// A unicast discovery peer: an IPv4 address and, optionally, the UDP port of
// one participant's metatraffic. Port 0: the well-known metatraffic ports of
// participant ids 0..3 of the domain (see docs/link.md, "Ports").
struct PeerLocator {
  std::uint8_t address[4]{0, 0, 0, 0};
  std::uint16_t port{0};
  std::string address_text() const;  // dotted quad
};
// "10.231.1.2" or "10.231.1.2:7412". Throws std::invalid_argument naming
// `what` and quoting the text when it is not a dotted-quad IPv4 address with
// an optional port in 1..65535.
PeerLocator parse_peer(std::string_view text, std::string_view what);
// A dotted-quad IPv4 address alone (for the bind address).
PeerLocator parse_ipv4(std::string_view text, std::string_view what);

struct LinkOptions {
  // DDS domain; give every test its own so they can run in parallel.
  int domain_id{0};
  // This machine site's id (the station names the machine it drives). All
  // topics are keyed by it and every endpoint joins the partition "telemill/m<id>".
  std::uint32_t machine_id{1};
  // Fast DDS XML profiles. Empty: the file named by FASTRTPS_DEFAULT_PROFILES_FILE
  // when that is set, else the shipped deploy/qos/telemill_link.xml.
  std::string qos_file;
  TransportKind transport{TransportKind::udp};
  // What the link does to packets this process receives. A symmetric link is
  // the same settings given to both processes (each impairs its own receipt).
  ImpairmentConfig impairment{};
  // Insert the impairment layer even when `impairment` is clean, so that the
  // partition switch (impairment()->set_partitioned) is available.
  bool impairment_layer{false};
  // Station side: setpoints carried per sample (N). Up to N-1 consecutive lost
  // samples lose no setpoint. 1..16.
  std::uint32_t setpoint_history{8};
  // Heartbeat write period; at most a third of peer_lease.
  std::chrono::nanoseconds heartbeat_period{std::chrono::milliseconds(50)};
  // The peer counts as lost after this long without a heartbeat on a clean
  // link. On a jittery one the threshold grows with the longest gap between
  // heartbeats seen lately (LinkQualityEstimator), up to the heartbeat
  // readers' DDS liveliness lease in the QoS profile (10 s shipped), which
  // stays the hard bound.
  std::chrono::nanoseconds peer_lease{std::chrono::seconds(1)};
  // Participant name shown by DDS tools; empty: "telemill-station-m<id>" / "telemill-machine-m<id>".
  std::string participant_name;

  // ---- discovery beyond one LAN ----
  // Unicast discovery peers, "ADDR" or "ADDR:PORT" (parse_peer). This
  // participant announces itself to each; the peer answers to the unicast
  // locators it announces. Needed wherever multicast does not reach the
  // other host (across a router, most VPNs and clouds).
  std::vector<std::string> peers;
  // false: no multicast at all, neither for discovery nor for data; only the
  // peers are announced to. The other side must then list this host, or be
  // listed by it.
  bool multicast{true};
  // Bind the UDP transport to this one local IPv4 address (empty: every
  // interface). On a host with several networks it keeps DDS on one.
  std::string bind_address;
  // ---- security ----
  // DDS Security (authentication, access control, AES-GCM on every topic)
  // when any setting of `security` is given. The library default, for code
  // that builds LinkOptions by hand (the tests), is unsecured; the binaries
  // refuse to start unless --security or --insecure says which (cli.hpp).
  SecurityOptions security{};
  // Set by --insecure: the caller chose to run without security. Refused
  // together with security settings.
  bool insecure{false};
  bool secured() const noexcept { return security.requested(); }

  void validate() const;
};

// ---- security ----
// For binaries: throws std::invalid_argument, saying how to make credentials,
// unless the options ask for security or explicitly for --insecure.
void require_security_choice(const LinkOptions& o);
// "secured (identity NAME, DIR)" or "INSECURE (...)", for the start-up log.
std::string describe_security(const LinkOptions& o);

// The shipped profile file (compiled-in path into the source tree).
std::string default_qos_file();
// The profile file an endpoint built with these options will load.
std::string resolve_qos_file(const LinkOptions& o);

}  // namespace telemill::link
