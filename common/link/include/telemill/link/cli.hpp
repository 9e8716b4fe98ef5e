#pragma once
// Command-line flags for a link endpoint, for binaries that use CLI11
// (header-only here so the library itself does not depend on CLI11):
//
//   telemill::link::LinkFlags flags;
//   telemill::link::add_link_flags(app, flags);
//   CLI11_PARSE(app, argc, argv);
//   telemill::link::LinkOptions o = telemill::link::to_options(flags);  // throws, naming the flag
//
// Flags: --domain --machine-id --qos --transport udp|shm --history N
//        --delay 250ms --jitter 125ms --jitter-dist normal|uniform|exponential|pareto
//        --jitter-order fifo|free --loss 3% --burst 5 --burst-model fixed|gilbert
//        --reorder 1% --reorder-delay 20ms --stall-after 10s --stall-for 3s --seed 1
//        --impair "delay=...,loss=..." (a whole spec; the single flags override it)
//        --peer ADDR[:PORT] (repeatable) --no-multicast --bind ADDR
//        --security DIR --identity NAME | --insecure (see add_security_flags)

#include <CLI/CLI.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemill/link/impairment.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/parse.hpp"

namespace telemill::link {

struct LinkFlags {
  int domain{0};
  unsigned machine_id{1};
  std::string qos, transport{"udp"}, impair;
  unsigned history{8};
  std::string delay, jitter, jitter_dist, jitter_order, loss, burst, burst_model, reorder, reorder_delay, stall_after,
      stall_for;
  std::uint64_t seed{1};
  bool impairment_layer{false};
  // ---- discovery beyond one LAN ----
  std::vector<std::string> peers;
  bool no_multicast{false};
  std::string bind;
  // ---- security ----
  std::string security_dir, identity;
  bool insecure{false};
};

// ---- discovery beyond one LAN ----
inline void add_discovery_flags(CLI::App& app, std::vector<std::string>& peers, bool& no_multicast, std::string& bind) {
  app.add_option("--peer", peers, "unicast discovery peer ADDR or ADDR:PORT (repeat for several)")
      ->take_all()
      ->allow_extra_args(false);
  app.add_flag("--no-multicast", no_multicast,
               "no multicast discovery or data: only the --peer hosts are announced to");
  app.add_option("--bind", bind, "bind the UDP transport to this local IPv4 address (default: every interface)");
}

// Fills the discovery part of `o` and checks it, naming the flag and the bad text.
inline void apply_discovery_flags(LinkOptions& o, const std::vector<std::string>& peers, bool no_multicast,
                                  const std::string& bind) {
  for (const auto& p : peers) parse_peer(p, "--peer");
  if (!bind.empty()) parse_ipv4(bind, "--bind");
  o.peers = peers;
  o.multicast = !no_multicast;
  o.bind_address = bind;
}

// ---- security ----
// --security DIR --identity NAME (credentials of `deploy/telemill pki`) or
// --insecure. A binary calls require_security_choice(to_options(flags)) to
// refuse a start that chose neither.
inline void add_security_flags(CLI::App& app, std::string& dir, std::string& identity, bool& insecure) {
  app.add_option("--security", dir, "DDS Security credentials directory (made by: deploy/telemill pki init DIR)");
  app.add_option("--identity", identity, "identity in the --security directory (deploy/telemill pki add ... --name)");
  app.add_flag("--insecure", insecure, "run the DDS link without authentication, access control or encryption");
}
inline void apply_security_flags(LinkOptions& o, const std::string& dir, const std::string& identity, bool insecure) {
  o.security.dir = dir;
  o.security.identity = identity;
  o.insecure = insecure;
}

inline void add_link_flags(CLI::App& app, LinkFlags& f) {
  app.add_option("--domain", f.domain, "DDS domain id (0..232)");
  app.add_option("--machine-id", f.machine_id, "machine id: the key and partition of every topic");
  app.add_option("--qos", f.qos, "Fast DDS XML profiles (default: FASTRTPS_DEFAULT_PROFILES_FILE or the shipped one)");
  app.add_option("--transport", f.transport, "udp | shm");
  app.add_option("--history", f.history, "setpoints per sample, 1..16 (N-1 consecutive losses lose nothing)");
  app.add_option("--impair", f.impair, "impairment spec, e.g. delay=250ms,jitter=50ms,loss=1%");
  app.add_option("--delay", f.delay, "one-way delay of packets this process receives, e.g. 250ms");
  app.add_option("--jitter", f.jitter, "delay spread, e.g. 50ms");
  app.add_option("--jitter-dist", f.jitter_dist, "normal | uniform | exponential | pareto");
  app.add_option("--jitter-order", f.jitter_order, "fifo (no reordering by jitter) | free");
  app.add_option("--loss", f.loss, "packet loss, 0.03 or 3%");
  app.add_option("--burst", f.burst, "mean packets per loss event (1 = independent)");
  app.add_option("--burst-model", f.burst_model, "fixed | gilbert");
  app.add_option("--reorder", f.reorder, "probability a packet is held back by --reorder-delay");
  app.add_option("--reorder-delay", f.reorder_delay, "how long a reordered packet is held back");
  app.add_option("--stall-after", f.stall_after, "start of a whole-link stall, from start-up");
  app.add_option("--stall-for", f.stall_for, "length of that stall");
  app.add_option("--seed", f.seed, "seed of the impairment's random stream");
  app.add_flag("--impairment-layer", f.impairment_layer, "insert the impairment layer even on a clean link");
  add_discovery_flags(app, f.peers, f.no_multicast, f.bind);
  add_security_flags(app, f.security_dir, f.identity, f.insecure);
}

inline LinkOptions to_options(const LinkFlags& f) {
  LinkOptions o;
  o.domain_id = f.domain;
  o.machine_id = f.machine_id;
  o.qos_file = f.qos;
  o.transport = parse_transport(f.transport);
  o.setpoint_history = f.history;
  o.impairment_layer = f.impairment_layer;
  ImpairmentConfig c = parse_impairment_spec(f.impair);
  if (!f.delay.empty()) c.delay = parse_duration(f.delay, "--delay");
  if (!f.jitter.empty()) c.jitter = parse_duration(f.jitter, "--jitter");
  if (!f.jitter_dist.empty()) c.jitter_dist = parse_jitter_distribution(f.jitter_dist);
  if (!f.jitter_order.empty()) c.order = parse_jitter_order(f.jitter_order);
  if (!f.loss.empty()) c.loss = parse_probability(f.loss, "--loss");
  if (!f.burst.empty()) c.burst_len = parse_number(f.burst, "--burst", 1.0, 1e6);
  if (!f.burst_model.empty()) c.burst_model = parse_burst_model(f.burst_model);
  if (!f.reorder.empty()) c.reorder = parse_probability(f.reorder, "--reorder");
  if (!f.reorder_delay.empty()) c.reorder_delay = parse_duration(f.reorder_delay, "--reorder-delay");
  if (!f.stall_after.empty()) c.stall_after = parse_duration(f.stall_after, "--stall-after");
  if (!f.stall_for.empty()) c.stall_for = parse_duration(f.stall_for, "--stall-for");
  if (c.stall_for.count() > 0 && c.stall_after.count() < 0) c.stall_after = Nanos{0};
  if (f.impair.empty() || f.seed != 1) c.seed = f.seed;
  o.impairment = c;
  apply_discovery_flags(o, f.peers, f.no_multicast, f.bind);
  apply_security_flags(o, f.security_dir, f.identity, f.insecure);
  o.validate();
  return o;
}

}  // namespace telemill::link
