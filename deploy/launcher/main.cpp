// telemill-demo: the loopback demo. Starts the machine site and the operator
// station as two processes on this host, joined by DDS over a link impaired
// inside each process (delay, jitter, loss, bursts), lets the simulated
// operator run its task, then stops both and merges what they report.

#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "demo_pki.hpp"
#include "preflight.hpp"
#include "process.hpp"
#include "summary.hpp"
#include "telemill/core/clock.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/parse.hpp"
#include "telemill/operator_station/tasks.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using telemill::demo::Child;

namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void on_signal(int) {
  g_interrupted.store(true);
}

struct Options {
  std::string duration{"60s"};
  std::string delay{"250ms"};
  std::string jitter{"0"};
  std::string jitter_dist{"normal"};
  std::string jitter_order{"fifo"};
  std::string jitter_max;
  std::string loss{"0"};
  double burst{1.0};
  std::string reorder{"0"};
  std::string task{"trace-bump"};
  std::string profile{"sherline-2001"};
  std::string device{"suzuki-2001"};
  std::string scene;
  std::string contact{"sliding"};
  std::string flat_model{"exact"};
  double haptic_rate_hz{1000.0};
  double analysis_rate_hz{0.0};  // 0: the profile's
  std::string summary;
  std::string out{"out/demo"};
  std::string transport{"udp"};
  std::string playout{"auto"};
  std::string kill;           // "machine@10s" or "operator@10s"
  std::string restart_after;  // restart the killed process after this long
  std::string stall;          // "10s+3s": the whole link stalls at 10 s for 3 s
  int domain{-1};
  std::uint32_t machine_id{1};
  std::uint64_t seed{1};
  bool quiet{false};
  // ---- two hosts (network namespaces) ----
  std::vector<std::string> peers;  // passed to both children
  bool no_multicast{false};
  std::string machine_netns, station_netns;
  // ---- security ----
  std::string pki{"out/pki"};
  bool insecure{false};
};

// ---- two hosts (network namespaces) ----
// `ip netns exec NAME` execs the program in place (no fork), so the child's
// pid stays the program's and signals reach it.
std::string find_ip() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (::access(p, X_OK) == 0) return p;
  }
  throw std::runtime_error("--machine-netns/--station-netns: the 'ip' program (iproute2) is not installed");
}

void check_netns(const std::string& name, const char* flag) {
  if (name.empty()) return;
  if (name.find('/') != std::string::npos || name == "." || name == "..") {
    throw std::invalid_argument(std::string(flag) + " = '" + name + "': not a namespace name");
  }
  if (!fs::exists(fs::path("/run/netns") / name)) {
    throw std::invalid_argument(std::string(flag) + " = '" + name +
                                "': no such network namespace (see 'ip netns list'; deploy/netns makes them)");
  }
}

std::vector<std::string> in_netns(const std::string& netns, std::vector<std::string> argv) {
  if (netns.empty()) return argv;
  std::vector<std::string> a = {find_ip(), "netns", "exec", netns};
  a.insert(a.end(), argv.begin(), argv.end());
  return a;
}

// A rate as the child parses it back, to the last bit (to_string keeps six decimals).
std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string impairment_spec(const Options& o, std::chrono::nanoseconds stall_at, std::chrono::nanoseconds stall_for) {
  std::string s = "delay=" + o.delay + ",jitter=" + o.jitter + ",dist=" + o.jitter_dist + ",order=" + o.jitter_order +
                  (o.jitter_max.empty() ? std::string() : ",jitter_max=" + o.jitter_max) + ",loss=" + o.loss +
                  ",burst=" + std::to_string(o.burst) + ",reorder=" + o.reorder + ",seed=" + std::to_string(o.seed);
  if (stall_for.count() > 0) {
    s += ",stall_after=" + telemill::link::format_duration(stall_at) +
         ",stall_for=" + telemill::link::format_duration(stall_for);
  }
  return s;
}

struct Fault {
  std::string who;  // "machine" or "operator"
  std::chrono::nanoseconds at{0};
  std::optional<std::chrono::nanoseconds> restart_after;
};

std::optional<Fault> parse_fault(const Options& o) {
  if (o.kill.empty()) {
    if (!o.restart_after.empty()) throw std::invalid_argument("--restart-after: needs --kill");
    return std::nullopt;
  }
  const auto at = o.kill.find('@');
  if (at == std::string::npos)
    throw std::invalid_argument("--kill: expected WHO@TIME such as machine@10s, got '" + o.kill + "'");
  Fault f;
  f.who = o.kill.substr(0, at);
  if (f.who != "machine" && f.who != "operator") {
    throw std::invalid_argument("--kill: WHO must be machine or operator, got '" + f.who + "'");
  }
  f.at = telemill::link::parse_duration(o.kill.substr(at + 1), "--kill");
  if (!o.restart_after.empty()) f.restart_after = telemill::link::parse_duration(o.restart_after, "--restart-after");
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "telemill demo: the operator station and the machine site as two processes joined by DDS over an\n"
      "artificially slow link; the simulated operator runs a task, both sides report, one summary results."};
  Options o;
  cli.add_option("--duration", o.duration, "length of the operator's run (e.g. 60s, 2min)")->capture_default_str();
  cli.add_option("--delay", o.delay, "one-way link delay (e.g. 250ms, 1.3s, 20min)")->capture_default_str();
  cli.add_option("--jitter", o.jitter, "delay jitter (e.g. 50ms)")->capture_default_str();
  cli.add_option("--jitter-dist", o.jitter_dist, "jitter distribution: normal, uniform, exponential, pareto")
      ->capture_default_str();
  cli.add_option("--jitter-order", o.jitter_order,
                 "fifo: packets never overtake (a queue); free: each packet delayed on its own (reorders)")
      ->capture_default_str();
  cli.add_option("--jitter-max", o.jitter_max, "cap on the extra delay of one packet (default 10 x jitter)");
  cli.add_option("--loss", o.loss, "random packet loss (0.03 or 3%)")->capture_default_str();
  cli.add_option("--burst", o.burst, "mean packets lost per loss event")->capture_default_str();
  cli.add_option("--reorder", o.reorder, "probability that a packet is held back and overtaken")->capture_default_str();
  cli.add_option("--stall", o.stall, "stall the whole link: AT+FOR, e.g. 10s+3s");
  cli.add_option("--task", o.task, "operator task: trace-bump, raster, hard-push, rapid, thin-wall, random, plane-scan")
      ->capture_default_str();
  cli.add_option("--profile", o.profile, "machine profile: sherline-2001, hobby-router")->capture_default_str();
  cli.add_option("--device", o.device, "haptic device profile")->capture_default_str();
  cli.add_option(
      "--scene", o.scene,
      "plane, bump-ball, bump-flat, thin-wall, or a scene file (.toml) or bare STL part (default: the task's own)");
  cli.add_option("--contact", o.contact, "contact model: sliding or sticking")->capture_default_str();
  cli.add_option("--flat-model", o.flat_model,
                 "flat end mill on the bump (--scene bump-flat): exact, or thesis (Appendix B.2's approximation: "
                 "cutting face only)")
      ->capture_default_str();
  cli.add_option("--haptic-rate-hz", o.haptic_rate_hz, "operator station's haptic loop rate, in [100, 10000]")
      ->capture_default_str();
  cli.add_option("--analysis-rate-hz", o.analysis_rate_hz,
                 "operator station's analysis loop rate, in (0, 1000] and at most the haptic rate (0: the "
                 "profile's update rate)")
      ->capture_default_str();
  cli.add_option("--summary", o.summary, "write the summary as JSON to FILE");
  cli.add_option("--out", o.out, "directory for logs, the recording and pictures")->capture_default_str();
  cli.add_option("--transport", o.transport, "DDS transport: udp or shm")->capture_default_str();
  cli.add_option("--playout-latency", o.playout, "machine playout latency (e.g. 300ms) or auto")->capture_default_str();
  cli.add_option("--domain", o.domain, "DDS domain id (default: derived from the process id)");
  cli.add_option("--machine-id", o.machine_id, "machine id")->capture_default_str();
  cli.add_option("--seed", o.seed, "seed of the link impairment and the random task")->capture_default_str();
  cli.add_option("--kill", o.kill, "fault test: SIGKILL machine or operator at a time, e.g. machine@10s");
  cli.add_option("--restart-after", o.restart_after, "fault test: restart the killed process after this long");
  cli.add_flag("--quiet", o.quiet, "no live status line");
  // ---- two hosts (network namespaces) ----
  cli.add_option("--peer", o.peers, "unicast discovery peer ADDR[:PORT] for both children (repeat for several)")
      ->allow_extra_args(false);
  cli.add_flag("--no-multicast", o.no_multicast, "no multicast: the children find each other through --peer only");
  cli.add_option("--machine-netns", o.machine_netns, "run the machine site in this network namespace (as root)");
  cli.add_option("--station-netns", o.station_netns, "run the operator station in this network namespace (as root)");
  cli.add_option("--pki", o.pki, "DDS Security credentials of the demo, made on first use (deploy/telemill pki)")
      ->capture_default_str();
  cli.add_flag("--insecure", o.insecure, "run the link without DDS Security (no authentication, no encryption)");
  CLI11_PARSE(cli, argc, argv);

  bool started = false;  // a child may have left a status line unfinished
  try {
    // Bad input is named before anything starts, and before a long run.
    if (!o.summary.empty()) telemill::demo::check_writable(o.summary, "--summary");
    telemill::demo::check_station_choices(
        {o.profile, o.device, o.task, o.scene, o.haptic_rate_hz, o.analysis_rate_hz, o.flat_model});
    const auto duration = telemill::link::parse_duration(o.duration, "--duration");
    const auto delay = telemill::link::parse_duration(o.delay, "--delay");
    const auto jitter = telemill::link::parse_duration(o.jitter, "--jitter");
    std::chrono::nanoseconds stall_at{0}, stall_for{0};
    if (!o.stall.empty()) {
      const auto plus = o.stall.find('+');
      if (plus == std::string::npos) throw std::invalid_argument("--stall: expected AT+FOR such as 10s+3s");
      stall_at = telemill::link::parse_duration(o.stall.substr(0, plus), "--stall");
      stall_for = telemill::link::parse_duration(o.stall.substr(plus + 1), "--stall");
    }
    const std::optional<Fault> fault = parse_fault(o);
    const std::string spec = impairment_spec(o, stall_at, stall_for);
    if (o.domain < 0) o.domain = 1 + static_cast<int>(::getpid() % 200);
    // ---- two hosts (network namespaces) ----
    for (const auto& p : o.peers) (void)telemill::link::parse_peer(p, "--peer");
    if (o.no_multicast && o.peers.empty()) {
      throw std::invalid_argument(
          "--no-multicast: needs at least one --peer (both children get the same list, and "
          "without multicast nothing else announces one to the other)");
    }
    check_netns(o.machine_netns, "--machine-netns");
    check_netns(o.station_netns, "--station-netns");
    if ((!o.machine_netns.empty() || !o.station_netns.empty()) && o.transport != "udp") {
      throw std::invalid_argument("--transport " + o.transport +
                                  ": the halves run on separate (network namespace) hosts, which share no memory; "
                                  "use --transport udp");
    }

    const fs::path bin = fs::canonical("/proc/self/exe").parent_path();
    const fs::path out = fs::absolute(o.out);
    fs::create_directories(out);
    const fs::path machine_summary = out / "machine_summary.json";
    const fs::path station_summary = out / "station_summary.json";
    fs::remove(machine_summary);
    fs::remove(station_summary);

    std::vector<std::string> link_args = {
        "--link",    "dds",      "--domain", std::to_string(o.domain), "--transport",
        o.transport, "--impair", spec,       "--machine-id",           std::to_string(o.machine_id)};
    for (const auto& p : o.peers) link_args.insert(link_args.end(), {"--peer", p});
    if (o.no_multicast) link_args.push_back("--no-multicast");
    // ---- security: secured unless --insecure, with the demo's own PKI ----
    std::vector<std::string> machine_security = {"--insecure"}, station_security = {"--insecure"};
    std::string security_mode = "insecure";
    if (!o.insecure) {
      const fs::path pki = fs::absolute(o.pki);
      const telemill::demo::DemoIdentities ids = telemill::demo::ensure_demo_pki(pki, o.machine_id);
      machine_security = {"--security", pki.string(), "--identity", ids.machine};
      station_security = {"--security", pki.string(), "--identity", ids.station};
      security_mode = "secured";
    }
    auto machine_argv = [&](int incarnation) {
      std::vector<std::string> a = {
          (bin / "machine_site").string(),
          "--profile",
          o.profile,
          "--playout-latency",
          o.playout,
          "--summary",
          (incarnation == 0 ? machine_summary : out / "machine_summary_restarted.json").string()};
      // The machine site checks its path against the same part (defense in depth).
      a.insert(a.end(), {"--scene", o.scene.empty() ? telemill::default_scene_for_task(o.task) : o.scene});
      a.insert(a.end(), link_args.begin(), link_args.end());
      a.insert(a.end(), machine_security.begin(), machine_security.end());
      return in_netns(o.machine_netns, a);
    };
    auto operator_argv = [&](int incarnation, std::chrono::nanoseconds run_for) {
      std::vector<std::string> a = {
          (bin / "operator_station").string(),
          "--profile",
          o.profile,
          "--device",
          o.device,
          "--task",
          o.task,
          "--contact",
          o.contact,
          "--flat-model",
          o.flat_model,
          "--haptic-rate-hz",
          exact(o.haptic_rate_hz),
          "--analysis-rate-hz",
          exact(o.analysis_rate_hz),
          "--seed",
          std::to_string(o.seed),
          "--duration",
          std::to_string(telemill::to_seconds(run_for)),
          "--summary",
          (incarnation == 0 ? station_summary : out / "station_summary_restarted.json").string(),
          "--record",
          (out / (incarnation == 0 ? "recording" : "recording_restarted")).string(),
          "--plot",
          "--expect-delay",
          telemill::link::format_duration(delay + jitter)};
      if (!o.scene.empty()) a.insert(a.end(), {"--scene", o.scene});
      if (incarnation > 0) a.push_back("--anchor-on-status");
      if (!o.quiet && incarnation == 0) a.push_back("--status-line");
      a.insert(a.end(), link_args.begin(), link_args.end());
      a.insert(a.end(), station_security.begin(), station_security.end());
      return in_netns(o.station_netns, a);
    };

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    std::cerr << "telemill demo: " << o.task << " on " << o.profile << ", one-way delay " << o.delay
              << (o.jitter != "0" ? " +- " + o.jitter : "") << ", loss " << o.loss << ", domain " << o.domain
              << ", link " << (o.insecure ? "INSECURE (--insecure)" : "secured (credentials in " + o.pki + ")")
              << ", output in " << out.string() << "\n";
    if (!o.machine_netns.empty() || !o.station_netns.empty()) {
      std::cerr << "telemill demo: machine site in netns '" << o.machine_netns << "', operator station in netns '"
                << o.station_netns << "'" << (o.no_multicast ? ", multicast off" : "") << "\n";
    }

    // Both processes time a --stall from their own start-up, after this.
    const auto t_launch = std::chrono::steady_clock::now();
    started = true;
    auto machine = std::make_unique<Child>("machine_site", machine_argv(0), out / "machine_site.log");
    std::unique_ptr<Child> machine2;
    auto station = std::make_unique<Child>("operator_station", operator_argv(0, duration), out / "operator_station.log",
                                           /*pass_stdout=*/true);
    std::unique_ptr<Child> station2;

    const auto t0 = std::chrono::steady_clock::now();
    // CLOCK_MONOTONIC seconds, the clock of the station's recording.
    auto mono_s = [](std::chrono::steady_clock::time_point t) {
      return std::chrono::duration<double>(t.time_since_epoch()).count();
    };
    auto elapsed = [&] { return std::chrono::steady_clock::now() - t0; };
    // Discovery plus the command round trip happen before the task starts.
    const auto station_deadline = duration + (o.insecure ? 4 : 16) * delay + 60s;
    bool fault_done = !fault.has_value();
    bool restart_done = !(fault && fault->restart_after);
    std::chrono::nanoseconds killed_at{0};
    double kill_mono_s = -1.0;
    double restart_mono_s = -1.0;
    const Child* failed_machine = nullptr;

    while (!g_interrupted.load()) {
      if (!fault_done && elapsed() >= fault->at) {
        Child& victim = fault->who == "machine" ? *machine : *station;
        std::cerr << "\ntelemill demo: fault test: SIGKILL " << victim.name() << " (pid " << victim.pid() << ") at "
                  << telemill::link::format_duration(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed()))
                  << "\n";
        timespec now{};
        clock_gettime(CLOCK_MONOTONIC, &now);
        kill_mono_s = static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
        victim.signal(SIGKILL);
        victim.wait_for(5000ms);
        killed_at = std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed());
        fault_done = true;
      }
      if (fault_done && !restart_done && elapsed() >= killed_at + *fault->restart_after) {
        std::cerr << "telemill demo: restarting " << fault->who << "\n";
        restart_mono_s = mono_s(std::chrono::steady_clock::now());
        if (fault->who == "machine") {
          machine2 = std::make_unique<Child>("machine_site", machine_argv(1), out / "machine_site_restarted.log");
        } else {
          const auto left = duration - std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed());
          station2 = std::make_unique<Child>("operator_station",
                                             operator_argv(1, std::max(left, std::chrono::nanoseconds(5s))),
                                             out / "operator_station_restarted.log");
        }
        restart_done = true;
      }
      // The machine site runs until stopped: one that exits on its own (bad
      // input, a crash) failed, unless it was the fault test's victim.
      Child& machine_now = machine2 ? *machine2 : *machine;
      const bool machine_down_on_purpose = fault && fault->who == "machine" && fault_done && !machine2;
      if (!machine_down_on_purpose && !machine_now.running()) {
        failed_machine = &machine_now;
        break;
      }
      Child& current_station = station2 ? *station2 : *station;
      const bool station_over =
          (fault && fault->who == "operator" && !restart_done) ? false : !current_station.running();
      if (station_over && fault_done && restart_done) break;
      if (elapsed() > station_deadline) {
        std::cerr << "telemill demo: the operator station did not finish in time; stopping it\n";
        current_station.stop(3000ms);
        break;
      }
      std::this_thread::sleep_for(20ms);
    }

    if (failed_machine != nullptr) {
      if (station2) station2->stop(3000ms);
      station->stop(3000ms);
      const fs::path log = out / (machine2 ? "machine_site_restarted.log" : "machine_site.log");
      const std::string why = telemill::demo::last_error(log);
      throw std::runtime_error("the machine site stopped (exit " +
                               std::to_string(failed_machine->exit_code().value_or(255)) +
                               ") while the operator station ran: " + (why.empty() ? "it logged no error" : why) +
                               " (log: " + log.string() + ")");
    }
    // Let the machine play out what is still on the link and in its buffer.
    if (!g_interrupted.load()) std::this_thread::sleep_for(delay + jitter + 2s);
    Child& current_machine = machine2 ? *machine2 : *machine;
    current_machine.stop(5000ms);
    if (station2) station2->stop(3000ms);
    station->stop(3000ms);

    telemill::demo::SummaryInputs in;
    in.delay = delay;
    in.duration = duration;
    // A killed process writes no summary: the one that ran last reports.
    in.station_file = station2 ? out / "station_summary_restarted.json" : station_summary;
    in.machine_file = machine2 ? out / "machine_summary_restarted.json" : machine_summary;
    in.first_machine_file = machine_summary;
    in.station_exit = (station2 ? *station2 : *station).exit_code().value_or(255);
    in.machine_exit = current_machine.exit_code().value_or(255);
    in.fault = fault ? fault->who : std::string();
    in.restarted = fault && fault->restart_after.has_value();
    in.kill_mono_s = kill_mono_s;
    in.restart_mono_s = restart_mono_s;
    in.jitter = jitter;
    in.stall_at = stall_at;
    in.stall_for = stall_for;
    if (stall_for.count() > 0) {
      // Each process times the stall from its own start-up, after t_launch:
      // the window opens no later than either, and ends a second after the
      // stall as scheduled from t0 to cover their start-up.
      in.stall_from_mono_s = mono_s(t_launch) + telemill::to_seconds(stall_at);
      in.stall_to_mono_s = mono_s(t0) + telemill::to_seconds(stall_at + stall_for) + 1.0;
    }
    in.station_recording = out / (station2 ? "recording_restarted" : "recording") / "analysis.csv";
    if (station2) in.killed_station_recording = out / "recording" / "analysis.csv";
    if (!fs::exists(in.station_file)) {
      // The station refused to start (bad option, no machine site): its own error.
      const fs::path log = out / (station2 ? "operator_station_restarted.log" : "operator_station.log");
      const std::string why = telemill::demo::last_error(log);
      throw std::runtime_error("the operator station stopped (exit " + std::to_string(in.station_exit) +
                               ") before its run: " + (why.empty() ? "it logged no error" : why) +
                               " (log: " + log.string() + ")");
    }
    telemill::demo::Summary s = telemill::demo::merge(in);
    {
      nlohmann::json j = nlohmann::json::parse(s.json);
      j["security"] = security_mode;
      s.json = j.dump(2);
    }
    std::cout << "\n" << s.human << std::flush;
    if (!o.summary.empty()) {
      std::ofstream f(o.summary);
      if (!f) throw std::runtime_error("--summary " + o.summary + ": cannot write the summary");
      f << s.json << "\n";
    }
    std::ofstream(out / "summary.json") << s.json << "\n";
    return s.ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cout << std::flush;
    std::cerr << (started && !o.quiet ? "\n" : "") << "telemill demo: " << e.what() << "\n";
    return 2;
  }
}
