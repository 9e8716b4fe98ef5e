// bench_link_latency: setpoint latency from StationLink::send_setpoint() in one
// process to MachineLink's receipt in another, on this host, at 1 kHz.
// Both stamps are CLOCK_MONOTONIC of the same host. Prints percentiles per
// case: UDP loopback, shared memory, each also secured (DDS Security with
// governance ENCRYPT everywhere, credentials made by deploy/pki in a
// temporary directory), and UDP with an injected delay (where the figure of
// interest is the excess over the injected delay). The `discovery` case starts
// the station --discovery-runs times against a running machine endpoint,
// unsecured and secured in alternation, and prints the time from the station
// participant's start to the machine's heartbeat alive with both writers
// matched.
//
//   bench_link_latency [--seconds S] [--delay D] [--discovery-runs K] [--pki DIR]
//                      [--cases udp,udp+sec,shm,shm+sec,udp+delay,discovery]
// Unknown arguments (e.g. Google Benchmark flags from `telemill bench`) are ignored.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "../../link/test_support.hpp"
#include "telemill/link/machine_link.hpp"
#include "telemill/link/parse.hpp"

using namespace telemill;
using namespace telemill::link;

namespace {

struct NullInbox final : MachineInbox {
  void on_setpoint(const Setpoint&, MonoTime) noexcept override {}
  void on_command(const Command&, MonoTime) noexcept override {}
  void on_peer_alive(bool, MonoTime) noexcept override {}
};

class Collect final : public SetpointObserver {
 public:
  void on_setpoint_receipt(const SetpointReceipt& r) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    if (!r.recovered)
      us.push_back(static_cast<double>(r.rx_time_ns - r.write_time_ns) * 1e-3);
    else
      ++recovered;
  }
  std::mutex mu;
  std::vector<double> us;
  std::size_t recovered{0};
};

std::string peer_path() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  std::string self = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("./bench_link_latency");
  return self.substr(0, self.rfind('/') + 1) + "telemill_link_peer";
}

double pct(const std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

// ---- security ----
// A PKI for the secured cases, made once: deploy/pki init + two identities
// (or --pki DIR: one that holds bench-machine and bench-station, e.g. with
// another governance).
std::string g_pki_dir;
bool g_pki_made = false;  // removed at the end when the benchmark made it
std::string bench_pki() {
  std::string& dir = g_pki_dir;
  if (!dir.empty()) return dir;
  const std::string d = "/tmp/telemill-bench-pki-" + std::to_string(getpid());
  const std::string pki = std::string(TELEMILL_DEPLOY_DIR) + "/pki";
  const std::string cmd = "rm -rf " + d + " && " + pki + " init " + d + " >/dev/null && " + pki + " add " + d +
                          " --role machine --name bench-machine --machines 1 >/dev/null && " + pki + " add " + d +
                          " --role station --name bench-station --machines 1 >/dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("cannot make the benchmark's PKI with " + pki);
  dir = d;
  g_pki_made = true;
  return dir;
}

void secure(LinkOptions& o, std::vector<std::string>& station_args, bool secured) {
  if (!secured) {
    station_args.push_back("--insecure");
    return;
  }
  o.security.dir = bench_pki();
  o.security.identity = "bench-machine";
  station_args.insert(station_args.end(), {"--security", o.security.dir, "--identity", "bench-station"});
}

double discovery_ms(const telemill::link::test::Child& station) {
  for (const auto& l : station.lines()) {
    if (l.rfind("DISCOVERY_MS ", 0) == 0) return std::stod(l.substr(13));
  }
  return -1.0;
}

int run_case(const std::string& name, const std::string& transport, std::chrono::nanoseconds delay, int domain,
             double seconds, bool secured) {
  Collect c;
  NullInbox inbox;
  LinkOptions o;
  o.domain_id = domain;
  o.transport = parse_transport(transport);
  o.impairment.delay = delay;
  o.impairment.max_queued_packets = 1'000'000;
  const auto count = static_cast<std::uint64_t>(seconds * 1000.0);
  std::vector<std::string> args{peer_path(),
                                "--role",
                                "station",
                                "--domain",
                                std::to_string(domain),
                                "--transport",
                                transport,
                                "--count",
                                std::to_string(count),
                                "--rate",
                                "1000",
                                "--linger",
                                "0.5"};
  secure(o, args, secured);
  MachineLink link(o, inbox, &c);
  telemill::link::test::Child station(args);
  if (!station.started() || station.wait_exit(std::chrono::seconds(static_cast<int>(seconds) + 60)) != 0) {
    std::fprintf(stderr, "%s: the station process failed (%s)\n", name.c_str(), peer_path().c_str());
    return 1;
  }
  std::vector<double> v;
  std::size_t recovered = 0;
  {
    std::lock_guard<std::mutex> lk(c.mu);
    v = c.us;
    recovered = c.recovered;
  }
  const std::size_t warmup = std::min<std::size_t>(200, v.size() / 10);
  v.erase(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(warmup));
  const double d_us = static_cast<double>(delay.count()) * 1e-3;
  for (auto& x : v) x -= d_us;
  std::sort(v.begin(), v.end());
  const LinkStats s = link.stats();
  std::printf("%-12s %-4s %-4s %8zu %9.1f %9.1f %9.1f %9.1f %10.1f %6llu %5zu %9.1f%s\n", name.c_str(),
              transport.c_str(), secured ? "sec" : "-", v.size(), pct(v, 0.5), pct(v, 0.9), pct(v, 0.99), pct(v, 0.999),
              v.empty() ? 0.0 : v.back(), static_cast<unsigned long long>(s.setpoints_missing), recovered,
              discovery_ms(station), delay.count() > 0 ? "   (figures are latency minus the injected delay)" : "");
  if (link.has_impairment_layer()) {
    const ImpairmentStats is = link.impairment_stats();
    std::printf(
        "%-12s      impairment worker: %llu packets queued and delivered, %llu later than 100 us, "
        "%llu later than 1 ms, latest %.1f us\n",
        "", static_cast<unsigned long long>(is.delivered), static_cast<unsigned long long>(is.late_over_100us),
        static_cast<unsigned long long>(is.late_over_1ms), static_cast<double>(is.max_late_ns) * 1e-3);
  }
  std::fflush(stdout);
  return 0;
}

// Station starts against one running machine endpoint per mode, alternating
// the modes so that both see the same host load.
int run_discovery(int domain_plain, int domain_sec, int runs) {
  NullInbox inbox_plain, inbox_sec;
  LinkOptions plain, sec;
  plain.domain_id = domain_plain;
  sec.domain_id = domain_sec;
  std::vector<std::string> unused;
  secure(sec, unused, true);
  MachineLink machine_plain(plain, inbox_plain);
  MachineLink machine_sec(sec, inbox_sec);
  std::vector<double> ms[2];
  for (int i = 0; i < 2 * runs; ++i) {
    const bool secured = i % 2 == 1;
    std::vector<std::string> args{
        peer_path(), "--role", "station", "--domain", std::to_string(secured ? domain_sec : domain_plain),
        "--count",   "10",     "--rate",  "1000",     "--linger",
        "0"};
    LinkOptions ignored;
    secure(ignored, args, secured);
    telemill::link::test::Child station(args);
    if (!station.started() || station.wait_exit(std::chrono::seconds(60)) != 0) {
      std::fprintf(stderr, "discovery: the station process failed\n");
      return 1;
    }
    ms[secured ? 1 : 0].push_back(discovery_ms(station));
  }
  for (int m = 0; m < 2; ++m) {
    std::sort(ms[m].begin(), ms[m].end());
    std::printf(
        "discovery    udp  %-4s %8zu runs: station start to machine alive and matched, p50 %.1f ms, max %.1f ms,"
        " min %.1f ms\n",
        m == 1 ? "sec" : "-", ms[m].size(), pct(ms[m], 0.5), ms[m].back(), ms[m].front());
  }
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10.0;
  std::chrono::nanoseconds delay = std::chrono::milliseconds(50);
  std::string cases = "udp,udp+sec,shm,shm+sec,udp+delay,discovery";
  int discovery_runs = 10;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--seconds" && i + 1 < argc)
        seconds = parse_number(argv[++i], "--seconds", 1.0, 3600.0);
      else if (a == "--delay" && i + 1 < argc)
        delay = parse_duration(argv[++i], "--delay");
      else if (a == "--cases" && i + 1 < argc)
        cases = argv[++i];
      else if (a == "--pki" && i + 1 < argc)
        g_pki_dir = argv[++i];
      else if (a == "--discovery-runs" && i + 1 < argc)
        discovery_runs = static_cast<int>(parse_number(argv[++i], "--discovery-runs", 1.0, 1000.0));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_link_latency: %s\n", e.what());
    return 2;
  }
  std::printf("setpoint latency, send_setpoint() -> MachineLink receipt, two processes, 1 kHz, %.0f s per case\n",
              seconds);
  std::printf("%-12s %-4s %-4s %8s %9s %9s %9s %9s %10s %6s %5s %9s\n", "case", "tx", "sec", "samples", "p50_us",
              "p90_us", "p99_us", "p999_us", "max_us", "miss", "recov", "disc_ms");
  int rc = 0;
  int domain = 140 + static_cast<int>(getpid() % 40);  // apart from the tests' domains
  std::vector<std::string> list;
  for (std::size_t pos = 0; pos <= cases.size();) {
    const std::size_t end = std::min(cases.find(',', pos), cases.size());
    list.push_back(cases.substr(pos, end - pos));
    pos = end + 1;
  }
  try {
    for (const auto& c : list) {
      if (c == "udp" || c == "shm") {
        rc |= run_case("no-delay", c, std::chrono::nanoseconds(0), domain++, seconds, false);
      } else if (c == "udp+sec" || c == "shm+sec") {
        rc |= run_case("no-delay", c.substr(0, 3), std::chrono::nanoseconds(0), domain++, seconds, true);
      } else if (c == "udp+delay" || c == "shm+delay") {
        rc |= run_case("delay=" + format_duration(delay), c.substr(0, 3), delay, domain++, seconds, false);
      } else if (c == "discovery") {
        rc |= run_discovery(domain, domain + 1, discovery_runs);
        domain += 2;
      } else {
        std::fprintf(stderr,
                     "bench_link_latency: unknown case '%s' (udp, shm, udp+sec, shm+sec, udp+delay, shm+delay, "
                     "discovery)\n",
                     c.c_str());
        rc = 2;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_link_latency: %s\n", e.what());
    rc = 2;
  }
  if (g_pki_made) std::filesystem::remove_all(g_pki_dir);
  return rc;
}
