// bench_fleet: a workshop on one DDS domain from one host. Starts N
// lightweight machine sites (the real MachineLink and a 50 Hz status
// publisher, no servo simulation) and M stations (FleetStation: one
// participant connected to every M-th machine), each its own process and one
// participant, with simple discovery (multicast SPDP) or through a Discovery
// Server process of its own. Measures each process's discovery time (start to
// matched all it should), its CPU over a steady window (/proc utime+stime),
// its memory (VmRSS, Pss), and the status rate the stations receive.
//
//   bench_fleet [--sites 50] [--stations 5] [--mode simple|server|both] [--duration 20s]
//               [--discovery-timeout 60s] [--domain 195] [--json]
//
// Exit code: 0 when every process connected and every station heard each of
// its machines in the window; 1 otherwise; 2 for bad options; 130 when
// interrupted. Children are always killed and reaped.

#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "fleet_children.hpp"
#include "fleet_options.hpp"
#include "fleet_proc.hpp"
#include "fleet_report.hpp"

using namespace telemill::fleet;

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

void load_average(double out[3]) {
  std::ifstream f("/proc/loadavg");
  f >> out[0] >> out[1] >> out[2];
}

struct Member {
  enum class Role { site, station, server } role{Role::site};
  std::vector<std::uint32_t> machines;  // a station's
  std::unique_ptr<ChildProcess> proc;
  std::size_t seen{0};  // lines parsed so far
  bool open{true};
  std::int64_t connected_ns{0};
  std::vector<std::vector<std::string>> marks;  // fields of each MARK line
};

std::vector<std::string> split(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> f;
  for (std::string w; in >> w;) f.push_back(w);
  return f;
}

// Reads every child's output for up to `wait`, or until `done()` holds.
template <class Done>
void pump_all(std::vector<Member>& ms, std::chrono::milliseconds wait, Done&& done) {
  const auto until = std::chrono::steady_clock::now() + wait;
  for (;;) {
    std::vector<pollfd> fds;
    for (auto& m : ms) {
      if (m.open) fds.push_back({m.proc->stdout_fd(), POLLIN, 0});
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
    if (done() || g_stop || left.count() <= 0) return;
    (void)poll(fds.data(), fds.size(), static_cast<int>(std::min<long>(left.count(), 50)));
    for (auto& m : ms) {
      if (!m.open) continue;
      m.open = m.proc->pump();
      auto& lines = m.proc->lines();
      for (; m.seen < lines.size(); ++m.seen) {
        const auto f = split(lines[m.seen]);
        if (f.size() >= 2 && f[0] == "CONNECTED") m.connected_ns = std::stoll(f[1]);
        if (f.size() >= 2 && f[0] == "MARK") m.marks.push_back(f);
      }
    }
  }
}

ProcResult proc_result(const Member& m, const ProcSample& a, const ProcSample& b, double window_s) {
  ProcResult r;
  r.connected = m.connected_ns != 0;
  r.exited_early = !m.open || !a.ok || !b.ok;
  if (r.connected) r.discovery_ms = static_cast<double>(m.connected_ns - m.proc->spawn_ns()) * 1e-6;
  if (a.ok && b.ok && window_s > 0) r.cpu_pct = 100.0 * (b.cpu_s - a.cpu_s) / window_s;
  r.cpu_start_s = a.cpu_s;
  r.rss_mib = b.rss_mib;
  r.pss_mib = b.pss_mib;
  r.threads = b.threads;
  return r;
}

RunResult run_mode(const FleetOptions& o, Discovery mode) {
  RunResult r;
  r.mode = mode;
  r.sites = o.sites;
  r.stations = o.stations;
  r.cores = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  load_average(r.load_at_start);
  const std::string exe = self_exe();
  const std::string domain = std::to_string(o.domain);
  std::vector<std::string> env;
  std::vector<Member> ms;
  ms.reserve(static_cast<std::size_t>(o.sites + o.stations + 1));
  if (mode == Discovery::server) {
    const std::string port = std::to_string(discovery_server_port(o.domain));
    env.push_back("ROS_DISCOVERY_SERVER=127.0.0.1:" + port);
    Member m;
    m.role = Member::Role::server;
    m.proc = std::make_unique<ChildProcess>(
        std::vector<std::string>{exe, "--child", "server", "--domain", domain, "--port", port},
        std::vector<std::string>{});
    ms.push_back(std::move(m));
    pump_all(ms, std::chrono::seconds(10), [&] { return ms[0].connected_ns != 0 || !ms[0].open; });
    if (ms[0].connected_ns == 0) {
      r.problems.push_back("the discovery server did not start on 127.0.0.1:" + port);
      return r;
    }
  }
  for (int k = 1; k <= o.sites; ++k) {
    Member m;
    m.role = Member::Role::site;
    m.proc = std::make_unique<ChildProcess>(
        std::vector<std::string>{exe, "--child", "site", "--domain", domain, "--machine-id", std::to_string(k)}, env);
    ms.push_back(std::move(m));
  }
  for (int s = 0; s < o.stations; ++s) {
    Member m;
    m.role = Member::Role::station;
    m.machines = machines_of_station(s, o.stations, o.sites);
    std::string ids;
    for (auto id : m.machines) {
      if (!ids.empty()) ids.push_back(',');
      ids.append(std::to_string(id));
    }
    m.proc = std::make_unique<ChildProcess>(
        std::vector<std::string>{exe, "--child", "station", "--domain", domain, "--machines", ids}, env);
    ms.push_back(std::move(m));
  }
  auto all_connected = [&] {
    for (const auto& m : ms) {
      if (m.connected_ns == 0 && m.open) return false;
    }
    return true;
  };
  pump_all(ms, std::chrono::duration_cast<std::chrono::milliseconds>(o.discovery_timeout), all_connected);
  // Discovery traffic settles before the steady window.
  pump_all(ms, std::chrono::seconds(2), [] { return false; });
  if (g_stop) {
    r.interrupted = true;
    return r;
  }

  load_average(r.load_before);
  std::vector<ProcSample> a, b;
  for (auto& m : ms) {
    a.push_back(sample_proc(m.proc->pid()));
    if (m.role != Member::Role::server) m.proc->send("mark");
  }
  const std::int64_t t0 = mono_ns();
  pump_all(ms, std::chrono::duration_cast<std::chrono::milliseconds>(o.duration), [] { return false; });
  for (auto& m : ms) {
    b.push_back(sample_proc(m.proc->pid()));
    if (m.role != Member::Role::server) m.proc->send("mark");
  }
  const std::int64_t t1 = mono_ns();
  load_average(r.load_after);
  r.window_s = static_cast<double>(t1 - t0) * 1e-9;
  pump_all(ms, std::chrono::seconds(5), [&] {
    for (const auto& m : ms) {
      if (m.role != Member::Role::server && m.open && m.marks.size() < 2) return false;
    }
    return true;
  });
  if (g_stop) {
    r.interrupted = true;
    return r;
  }

  for (std::size_t i = 0; i < ms.size(); ++i) {
    const Member& m = ms[i];
    const ProcResult pr = proc_result(m, a[i], b[i], r.window_s);
    if (m.role == Member::Role::server) {
      r.server.push_back(pr);
      if (pr.exited_early) r.problems.push_back("the discovery server exited during the run");
      continue;
    }
    const bool site = m.role == Member::Role::site;
    (site ? r.site : r.station).push_back(pr);
    const std::string who = site ? "site m" + std::to_string(i - (mode == Discovery::server ? 1 : 0) + 1)
                                 : "station " + std::to_string(r.station.size());
    if (!pr.connected) r.problems.push_back(who + " did not connect within the discovery timeout");
    if (pr.exited_early) r.problems.push_back(who + " exited during the run");
    if (m.marks.size() < 2) {
      r.problems.push_back(who + " did not report its counters");
      continue;
    }
    const auto& m0 = m.marks[0];
    const auto& m1 = m.marks[1];
    const double dt = static_cast<double>(std::stoll(m1[1]) - std::stoll(m0[1])) * 1e-9;
    if (site) {
      r.site_sent_hz.push_back(static_cast<double>(std::stoull(m1[2]) - std::stoull(m0[2])) / dt);
      continue;
    }
    StationRate sr;
    sr.machines = static_cast<int>(m.machines.size());
    sr.expected_hz = 50.0 * sr.machines;
    sr.refused = std::stoull(m1[2]);
    sr.min_machine_hz = 1e9;
    for (std::size_t k = 0; k < m.machines.size() && 3 + k < m1.size() && 3 + k < m0.size(); ++k) {
      const double n = static_cast<double>(std::stoull(m1[3 + k]) - std::stoull(m0[3 + k]));
      sr.received_hz += n / dt;
      sr.min_machine_hz = std::min(sr.min_machine_hz, n / dt);
      if (n == 0) {
        ++sr.silent_machines;
        r.problems.push_back(who + " received no status from machine " + std::to_string(m.machines[k]) +
                             " in the window");
      }
    }
    r.rates.push_back(sr);
  }
  return r;  // the members' destructors stop and reap every child
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "--child") return child_main(argc - 2, argv + 2);
  FleetOptions o;
  try {
    o = parse_fleet_options(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fleet: %s\n%s", e.what(), fleet_usage());
    return 2;
  }
  if (o.help) {
    std::printf("%s", fleet_usage());
    return 0;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  // Simple discovery means simple: a server named in the environment would
  // turn every participant into its client.
  unsetenv("ROS_DISCOVERY_SERVER");
  nlohmann::json runs = nlohmann::json::array();
  int rc = 0;
  for (const Discovery mode : o.modes) {
    RunResult r;
    try {
      r = run_mode(o, mode);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_fleet: %s\n", e.what());
      return 1;
    }
    if (r.interrupted) {
      std::fprintf(stderr, "bench_fleet: interrupted; every child process was stopped\n");
      return 130;
    }
    if (!r.problems.empty()) rc = 1;
    if (o.json)
      runs.push_back(to_json(r));
    else
      print_table(r);
  }
  if (o.json) std::printf("%s\n", runs.dump(2).c_str());
  return rc;
}
