#pragma once
// The attacker of the security tests: a plain Fast DDS participant, with or
// without credentials, that uses the project's own types, topics, QoS
// profiles and a machine's partition to try everything a hostile peer could:
// a writer and a reader on each of the six topics, then, for the run, enable
// and home commands, a setpoint stream of its own session, forged heartbeats
// of both sides and forged statuses and acks, while it reads whatever it can.
// It reports what the library let it create, what matched, and what it read.

#include <cstdint>
#include <string>

#include "telemill/link/link_options.hpp"

namespace telemill::link::test {

struct AttackReport {
  bool participant{false};
  int topics{0}, writers{0}, readers{0};
  int writer_matches{0};  // remote readers ever matched, all writers together
  int reader_matches{0};  // remote writers ever matched, all readers together
  std::uint64_t written{0}, read{0};
};

// Which side it poses as: "station" writes setpoints, commands and the
// station heartbeat and reads status, acks and the machine heartbeat;
// "machine" the reverse; "all" both.
// `o.security` empty: no credentials at all. `skip_crl`: do not load the
// revocation list (a revoked attacker would not). Runs for `duration_s`.
AttackReport run_attack(const LinkOptions& o, const std::string& side, bool skip_crl, double duration_s);
std::string to_string(const AttackReport& r);

}  // namespace telemill::link::test
