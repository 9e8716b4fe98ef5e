#pragma once
// bench_fleet's command line: validated values, errors that name the option.

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace telemill::fleet {

enum class Discovery { simple, server };
const char* to_string(Discovery d);

struct FleetOptions {
  int sites{50};
  int stations{5};
  std::vector<Discovery> modes{Discovery::simple, Discovery::server};  // run in this order
  std::chrono::nanoseconds duration{std::chrono::seconds(20)};         // the steady window
  std::chrono::nanoseconds discovery_timeout{std::chrono::seconds(60)};
  int domain{195};
  bool json{false};
  bool help{false};
};

// Throws std::invalid_argument naming the option and quoting the bad text.
// Google Benchmark flags (--benchmark_*), which `deploy/telemill bench` passes
// to every benchmark, are ignored.
FleetOptions parse_fleet_options(int argc, char** argv);
const char* fleet_usage();

// The machine ids station `s` of `stations` is connected to (1-based ids,
// machine k to station (k-1) mod stations).
std::vector<std::uint32_t> machines_of_station(int s, int stations, int sites);

// The discovery server's UDP port for a domain: apart from every RTPS port
// the domains 0..232 use on this host for up to 100 participants.
int discovery_server_port(int domain);

}  // namespace telemill::fleet
