#pragma once
// The demo's own credentials: on first use, deploy/pki makes a PKI in a
// directory (an identity CA, a permissions CA, the governance) and a station
// and a machine identity for the demo's machine id; later runs reuse them.

#include <cstdint>
#include <filesystem>
#include <string>

namespace telemill::demo {

struct DemoIdentities {
  std::string station, machine;  // names under DIR/identities
};

// The identity names the demo uses for a machine id.
DemoIdentities demo_identities(std::uint32_t machine_id);

// Makes whatever is missing in `dir` (serialised across launchers by a lock
// file, so two demos starting at once share one PKI). Throws
// std::runtime_error with deploy/pki's own message when it fails.
DemoIdentities ensure_demo_pki(const std::filesystem::path& dir, std::uint32_t machine_id);

}  // namespace telemill::demo
