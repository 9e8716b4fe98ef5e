// telemill_link_peer: the other process of the link tests and benchmarks.
//
//   --role machine  runs a MachineLink; counts the setpoints it is handed and
//                   checks their order; publishes a status every 20 ms whose
//                   counters carry what it saw (received = setpoints delivered,
//                   rejected_total = order violations, executed = commands);
//                   acknowledges every command.
//   --role station  runs a StationLink; waits for the machine site, streams
//                   --count setpoints at --rate Hz in session --session (x
//                   counting up 1 um per setpoint, y fixed at --y-mm), sends
//                   one command, then lingers --linger seconds and exits 0.
//   --role attack   a hostile participant (tests/link/attack.hpp) in the
//                   partition of --machine-id for --duration seconds, with the
//                   credentials given (--security/--identity, optionally
//                   forged --permissions-ca/--governance/--permissions) or
//                   none (--insecure); prints "ATTACK ..." with what it got.
// Like the real binaries it refuses to start without --security or --insecure.
// Prints "MODE secured|insecure", "READY" once its endpoint exists and
// "PEER_ALIVE 0|1" on changes.

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <string>
#include <thread>

#include "attack.hpp"
#include "telemill/link/cli.hpp"
#include "telemill/link/machine_link.hpp"
#include "telemill/link/parse.hpp"
#include "telemill/link/station_link.hpp"

namespace {

using namespace telemill;
using namespace telemill::link;

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop.store(true);
}

class MachineEcho final : public MachineInbox {
 public:
  void on_setpoint(const Setpoint& sp, MonoTime) noexcept override {
    if (have_ && sp.session_id == session_ && sp.sequence <= last_) violations_.fetch_add(1);
    have_ = true;
    session_ = sp.session_id;
    last_ = sp.sequence;
    last_seen_.store(sp.sequence);
    session_seen_.store(sp.session_id);
    received_.fetch_add(1);
  }
  void on_command(const Command& c, MonoTime) noexcept override {
    commands_.fetch_add(1);
    last_command_.store(c.command_id);
    pending_ack_.store(true);
  }
  void on_peer_alive(bool alive, MonoTime) noexcept override {
    std::printf("PEER_ALIVE %d\n", alive ? 1 : 0);
    std::fflush(stdout);
  }
  MachineStatus status(std::uint32_t machine_id) const {
    MachineStatus st;
    st.machine_id = machine_id;
    st.state = MachineState::running;
    st.session_id = session_seen_.load();
    st.last_sequence = last_seen_.load();
    st.counters.received = received_.load();
    st.counters.rejected_total = violations_.load();
    st.counters.executed = commands_.load();
    st.table_p_M = MachinePoint(1.0, 2.0, 3.0);
    return st;
  }
  std::atomic<bool> pending_ack_{false};
  std::atomic<std::uint64_t> last_command_{0};

 private:
  bool have_{false};
  std::uint64_t session_{0}, last_{0};
  std::atomic<std::uint64_t> last_seen_{0}, session_seen_{0}, received_{0}, violations_{0}, commands_{0};
};

class StationPrint final : public StationInbox {
 public:
  void on_status(const MachineStatus& st, MonoTime) noexcept override { last_received_.store(st.counters.received); }
  void on_ack(const CommandAck&, MonoTime) noexcept override { acks_.fetch_add(1); }
  void on_peer_alive(bool alive, MonoTime) noexcept override {
    std::printf("PEER_ALIVE %d\n", alive ? 1 : 0);
    std::fflush(stdout);
  }
  std::atomic<std::uint64_t> last_received_{0}, acks_{0};
};

int run_machine(const LinkOptions& o, double duration_s) {
  MachineEcho echo;
  MachineLink link(o, echo);
  std::printf("READY\n");
  std::fflush(stdout);
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  while (!g_stop.load()) {
    if (duration_s > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(duration_s)) break;
    if (echo.pending_ack_.exchange(false)) {
      CommandAck a;
      a.machine_id = o.machine_id;
      a.command_id = echo.last_command_.load();
      a.accepted = true;
      a.state_after = MachineState::ready;
      link.publish_ack(a);
    }
    link.publish_status(echo.status(o.machine_id));
    next += std::chrono::milliseconds(20);
    std::this_thread::sleep_until(next);
  }
  return 0;
}

int run_station(const LinkOptions& o, std::uint64_t count, double rate_hz, std::uint64_t session, double linger_s,
                double y_mm, double peer_timeout_s) {
  StationPrint inbox;
  const auto t0 = std::chrono::steady_clock::now();
  StationLink link(o, inbox);
  std::printf("READY\n");
  std::fflush(stdout);
  if (!link.wait_for_peer(
          std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(peer_timeout_s)))) {
    std::fprintf(stderr, "station peer: no machine site within %.0f s\n", peer_timeout_s);
    return 3;
  }
  // Participant start to the machine's heartbeat alive and both writers matched.
  std::printf("DISCOVERY_MS %.1f\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  std::fflush(stdout);
  // Discovery of the remaining endpoints settles shortly after the first match.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  Setpoint sp;
  sp.machine_id = o.machine_id;
  sp.session_id = session;
  sp.period_ns = period.count();
  for (std::uint64_t i = 0; i < count && !g_stop.load(); ++i) {
    sp.sequence = i;
    sp.source_time_ns = std::chrono::steady_clock::now().time_since_epoch().count();
    sp.p_M = MachinePoint(0.001 * static_cast<double>(i), y_mm, 0.0);
    link.send_setpoint(sp);
    next += period;
    std::this_thread::sleep_until(next);
  }
  Command c;
  c.machine_id = o.machine_id;
  c.command_id = 77;
  c.type = CommandType::feed_hold;
  link.send_command(c);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(linger_s);
  while (!g_stop.load() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const LinkStats s = link.stats();
  std::printf("STATION sent=%llu acks=%llu machine_received=%llu\n", static_cast<unsigned long long>(s.setpoints_sent),
              static_cast<unsigned long long>(inbox.acks_.load()),
              static_cast<unsigned long long>(inbox.last_received_.load()));
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"telemill link test peer"};
  std::string role;
  LinkFlags flags;
  std::uint64_t count = 1000, session = 1;
  double rate_hz = 1000.0, duration_s = 0.0, linger_s = 1.0, y_mm = 0.0, peer_timeout_s = 20.0;
  std::string forged_permissions_ca, forged_governance, forged_permissions, side = "all";
  app.add_option("--role", role, "machine | station | attack")->required();
  add_link_flags(app, flags);
  app.add_option("--count", count);
  app.add_option("--rate", rate_hz);
  app.add_option("--session", session);
  app.add_option("--duration", duration_s);
  app.add_option("--linger", linger_s);
  app.add_option("--y-mm", y_mm, "station: the y coordinate of every setpoint");
  app.add_option("--peer-timeout", peer_timeout_s, "station: seconds to wait for the machine site");
  app.add_option("--attack-side", side, "attack: pose as station, machine or all");
  bool skip_crl = false;
  app.add_flag("--no-crl", skip_crl, "attack: do not load the revocation list");
  app.add_option("--permissions-ca", forged_permissions_ca, "attack: this permissions CA instead of the directory's");
  app.add_option("--governance", forged_governance, "attack: this signed governance instead of the directory's");
  app.add_option("--permissions", forged_permissions, "attack: these signed permissions instead of the identity's");
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  try {
    LinkOptions o = to_options(flags);
    require_security_choice(o);
    std::printf("MODE %s\n", o.secured() ? "secured" : "insecure");
    std::fflush(stdout);
    if (role == "machine") return run_machine(o, duration_s);
    if (role == "station") return run_station(o, count, rate_hz, session, linger_s, y_mm, peer_timeout_s);
    if (role == "attack") {
      o.security.permissions_ca = forged_permissions_ca;
      o.security.governance = forged_governance;
      o.security.permissions = forged_permissions;
      std::printf("READY\n");
      std::fflush(stdout);
      std::printf("%s\n",
                  test::to_string(test::run_attack(o, side, skip_crl, duration_s > 0 ? duration_s : 5.0)).c_str());
      return 0;
    }
    std::fprintf(stderr, "unknown role '%s'\n", role.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemill_link_peer: %s\n", e.what());
    return 2;
  }
}
