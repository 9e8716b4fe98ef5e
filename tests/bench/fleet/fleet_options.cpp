#include "fleet_options.hpp"

#include <stdexcept>
#include <string_view>

#include "telemill/link/parse.hpp"

namespace telemill::fleet {

const char* to_string(Discovery d) {
  return d == Discovery::simple ? "simple" : "server";
}

const char* fleet_usage() {
  return "bench_fleet [--sites N] [--stations M] [--mode simple|server|both] [--duration 20s]\n"
         "            [--discovery-timeout 60s] [--domain D] [--json]\n"
         "  N lightweight machine sites (MachineLink + status at 50 Hz) and M stations (FleetStation,\n"
         "  each connected to every M-th machine), one DDS participant per process, on one domain.\n"
         "  Defaults: 50 sites, 5 stations, both modes, 20 s steady window, domain 195.\n";
}

namespace {

int parse_int(std::string_view text, std::string_view what, int lo, int hi) {
  const double v = link::parse_number(text, what, lo, hi);
  if (v != static_cast<double>(static_cast<int>(v))) {
    throw std::invalid_argument(std::string(what) + " = '" + std::string(text) + "': expected a whole number");
  }
  return static_cast<int>(v);
}

}  // namespace

FleetOptions parse_fleet_options(int argc, char** argv) {
  FleetOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto value = [&]() -> std::string_view {
      if (i + 1 >= argc) throw std::invalid_argument(std::string(a) + ": needs a value");
      return argv[++i];
    };
    if (a == "--sites") {
      o.sites = parse_int(value(), "--sites", 1, 200);
    } else if (a == "--stations") {
      o.stations = parse_int(value(), "--stations", 1, 50);
    } else if (a == "--mode") {
      const std::string_view m = value();
      if (m == "simple")
        o.modes = {Discovery::simple};
      else if (m == "server")
        o.modes = {Discovery::server};
      else if (m == "both")
        o.modes = {Discovery::simple, Discovery::server};
      else
        throw std::invalid_argument("--mode = '" + std::string(m) + "': expected simple, server or both");
    } else if (a == "--duration") {
      const std::string_view t = value();
      o.duration = link::parse_duration(t, "--duration");
      if (o.duration < std::chrono::seconds(1) || o.duration > std::chrono::hours(1)) {
        throw std::invalid_argument("--duration = '" + std::string(t) + "': must lie in [1 s, 1 h]");
      }
    } else if (a == "--discovery-timeout") {
      const std::string_view t = value();
      o.discovery_timeout = link::parse_duration(t, "--discovery-timeout");
      if (o.discovery_timeout < std::chrono::seconds(1) || o.discovery_timeout > std::chrono::minutes(10)) {
        throw std::invalid_argument("--discovery-timeout = '" + std::string(t) + "': must lie in [1 s, 10 min]");
      }
    } else if (a == "--domain") {
      // 232 would put the discovery server's port beyond 65535.
      o.domain = parse_int(value(), "--domain", 0, 231);
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--help" || a == "-h") {
      o.help = true;
    } else if (a.rfind("--benchmark_", 0) == 0) {
      continue;
    } else {
      throw std::invalid_argument("unknown option '" + std::string(a) + "' (try --help)");
    }
  }
  if (o.stations > o.sites) {
    throw std::invalid_argument("--stations = " + std::to_string(o.stations) + " is more than --sites = " +
                                std::to_string(o.sites) + ": every station needs a machine");
  }
  return o;
}

std::vector<std::uint32_t> machines_of_station(int s, int stations, int sites) {
  std::vector<std::uint32_t> ids;
  for (int k = 1; k <= sites; ++k) {
    if ((k - 1) % stations == s) ids.push_back(static_cast<std::uint32_t>(k));
  }
  return ids;
}

int discovery_server_port(int domain) {
  // RTPS uses 7400 + 250 d + {0, 1, 10 + 2p, 11 + 2p}; 7400 + 250 d + 240..249
  // is free for p < 115.
  return 7400 + 250 * domain + 245;
}

}  // namespace telemill::fleet
