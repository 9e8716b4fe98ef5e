// machine_site: the machine half of telemill. Loads a machine profile and a
// drive backend, runs the servo loop in real time, takes setpoints from the
// link or replays a CSV stream as if it had been received, and, given the
// scene, guards the part: every setpoint's move is checked before the core
// may play it.

#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/mman.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include "dds_edge.hpp"
#include "telemill/core/clock.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/link/cli.hpp"
#include "telemill/link/impairment.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/machine_link.hpp"
#include "telemill/link/parse.hpp"
#include "telemill/machine_site/app.hpp"
#include "telemill/machine_site/drive_config.hpp"
#include "telemill/machine_site/guarded_inbox.hpp"
#include "telemill/machine_site/path_monitor.hpp"
#include "telemill/machine_site/queued_sink.hpp"
#include "telemill/machine_site/scene_guard.hpp"
#include "telemill/machine_site/setpoint_csv.hpp"
#include "telemill/machine_site/summary.hpp"

namespace ms = telemill::machine_site;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

// "0.3s", "300ms"; "auto" gives -1 when allowed.
double parse_seconds(const std::string& text, const std::string& option, bool allow_auto) {
  if (allow_auto && text == "auto") return -1.0;
  return telemill::to_seconds(telemill::link::parse_duration(text, option));
}

// Runs the path monitor after every servo cycle, then whatever hook was there.
class MonitorHook final : public ms::CycleHook {
 public:
  MonitorHook(ms::PathMonitor& m, const ms::MachineCore& core, ms::CycleHook* next) : m_(m), core_(core), next_(next) {}
  void before_cycle(telemill::MonoTime now) noexcept override {
    m_.observe(core_);
    if (next_ != nullptr) next_->before_cycle(now);
  }

 private:
  ms::PathMonitor& m_;
  const ms::MachineCore& core_;
  ms::CycleHook* next_;
};

telemill::MachineProfile load_profile(const std::string& arg) {
  const std::filesystem::path p(arg);
  if (p.extension() == ".toml" || std::filesystem::exists(p)) return telemill::load_machine_profile(p);
  return telemill::machine_profile_by_name(arg);
}

// Page faults stall a real-time loop for milliseconds: lock the memory in.
void lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    spdlog::warn("memory not locked ({}); page faults may delay the servo loop", std::strerror(errno));
  }
}

void try_realtime(std::thread& t) {
  sched_param sp{};
  sp.sched_priority = 80;
  const int rc = pthread_setschedparam(t.native_handle(), SCHED_FIFO, &sp);
  if (rc != 0) {
    spdlog::warn("servo thread runs without SCHED_FIFO ({}); timing may jitter", std::strerror(rc));
  } else {
    spdlog::info("servo thread runs SCHED_FIFO priority {}", sp.sched_priority);
  }
}

void log_acks(ms::QueuedStatusSink& sink) {
  telemill::CommandAck ack;
  while (sink.pop_ack(ack)) {
    if (ack.accepted) {
      spdlog::info("command {} accepted, state {}", ack.command_id, telemill::to_string(ack.state_after));
    } else {
      spdlog::warn("command {} rejected: {} (state {})", ack.command_id, telemill::to_string(ack.reason),
                   telemill::to_string(ack.state_after));
    }
  }
}

// Logs the guard's refusals from the main thread, at most one line per
// second (the rest are counted and said with the next line).
class RefusalLog {
 public:
  void drain(ms::GuardedInbox& g, telemill::MonoTime now) {
    ms::GuardRefusal r;
    while (g.pop_refusal(r)) {
      if (now - last_ < std::chrono::seconds(1) && logged_) {
        ++suppressed_;
        continue;
      }
      logged_ = true;
      last_ = now;
      const std::string depth =
          std::isnan(r.depth_mm) ? std::string("depth not known") : "depth " + std::to_string(r.depth_mm) + " mm";
      if (r.first_point) {
        spdlog::warn("part guard refused session {} seq {}: first point ({:.4f}, {:.4f}, {:.4f}) {} ({}){}",
                     r.session_id, r.sequence, r.to_M.x(), r.to_M.y(), r.to_M.z(), ms::to_string(r.hit), depth,
                     suffix());
      } else {
        spdlog::warn(
            "part guard refused session {} seq {}: move ({:.4f}, {:.4f}, {:.4f}) -> ({:.4f}, {:.4f}, {:.4f}), braking "
            "to ({:.4f}, {:.4f}, {:.4f}), {} ({}){}",
            r.session_id, r.sequence, r.from_M.x(), r.from_M.y(), r.from_M.z(), r.to_M.x(), r.to_M.y(), r.to_M.z(),
            r.stop_M.x(), r.stop_M.y(), r.stop_M.z(), ms::to_string(r.hit), depth, suffix());
      }
    }
  }

 private:
  std::string suffix() {
    if (suppressed_ == 0) return {};
    const std::string s = "; " + std::to_string(suppressed_) + " more refused since the last line";
    suppressed_ = 0;
    return s;
  }
  telemill::MonoTime last_{};
  bool logged_{false};
  std::uint64_t suppressed_{0};
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"telemill machine site: runs the (simulated) mill and plays out setpoint streams"};
  std::string profile_arg = "sherline-2001";
  std::string backend = "sim";
  std::string drive_file;
  std::uint32_t machine_id = 1;
  double servo_rate_hz = 1000.0;
  double status_rate_hz = 50.0;
  std::string latency_arg = "0.3s";
  std::string stale_arg;
  double duration_s = -1.0;
  std::string log_level = "info";
  std::string summary_file;
  std::string setpoints_file;
  bool no_backlash_comp = false;
  std::vector<double> home_at;
  std::string link_kind = "none";
  int domain = 0;
  std::string transport = "udp";
  std::string impair;
  std::string qos_file;
  std::string scene;
  double guard_tolerance_mm = -1.0;
  // ---- discovery beyond one LAN ----
  std::vector<std::string> peers;
  bool no_multicast = false;
  std::string bind;
  std::string security_dir, identity;
  bool insecure = false;

  cli.add_option("--profile", profile_arg, "machine profile name (config/machines/NAME.toml) or file")
      ->capture_default_str();
  cli.add_option("--backend", backend, "drive backend")->check(CLI::IsMember({"sim"}))->capture_default_str();
  cli.add_option("--drive", drive_file, "drive parameter file (default: config/drives/<profile>.toml)");
  cli.add_option("--machine-id", machine_id, "machine id setpoints and commands must carry")->capture_default_str();
  cli.add_option("--servo-rate-hz", servo_rate_hz, "interpolator and step-generator update rate")
      ->check(CLI::Range(10.0, 100000.0))
      ->capture_default_str();
  cli.add_option("--status-rate-hz", status_rate_hz, "status publication rate")
      ->check(CLI::Range(0.1, 10000.0))
      ->capture_default_str();
  cli.add_option("--playout-latency", latency_arg, "constant playout latency (e.g. 0.3s, 300ms) or auto")
      ->capture_default_str();
  cli.add_option("--stale-after", stale_arg, "reject setpoints later than this (default: the playout latency)");
  cli.add_option("--duration", duration_s, "seconds to run (default: until the replay ends + 2 s, or SIGINT)");
  cli.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  cli.add_option("--summary", summary_file, "write final status and counters as JSON to FILE");
  cli.add_option("--setpoints", setpoints_file,
                 "replay a CSV setpoint stream (rx_s,session_id,sequence,source_time_ns,period_ns,x_mm,y_mm,z_mm)");
  cli.add_option("--home", home_at, "zero at this reference X Y Z before replaying (default: first setpoint)")
      ->expected(3);
  cli.add_flag("--no-backlash-comp", no_backlash_comp, "run without backlash compensation");
  cli.add_option("--link", link_kind, "none: no transport (use --setpoints); dds: the operator station over DDS")
      ->check(CLI::IsMember({"none", "dds"}))
      ->capture_default_str();
  cli.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  cli.add_option("--transport", transport, "DDS transport: udp or shm")->capture_default_str();
  cli.add_option("--impair", impair,
                 "link impairment of what this side receives, e.g. delay=250ms,jitter=20ms,loss=1%");
  cli.add_option("--qos", qos_file,
                 "Fast DDS XML profiles (default: FASTRTPS_DEFAULT_PROFILES_FILE or the shipped one)");
  cli.add_option("--scene", scene,
                 "the part (analytic scene name, scene file or bare STL): every setpoint's move is checked against "
                 "it before it plays, and the path monitor checks what the machine did");
  cli.add_option("--guard-tolerance", guard_tolerance_mm,
                 "mm the part guard shrinks the tool by (default: 0.02 on a mesh scene, 1e-6 on an analytic one)")
      ->check(CLI::Range(0.0, 0.999));
  telemill::link::add_discovery_flags(cli, peers, no_multicast, bind);
  telemill::link::add_security_flags(cli, security_dir, identity, insecure);
  CLI11_PARSE(cli, argc, argv);

  spdlog::set_level(spdlog::level::from_str(log_level));
  try {
    const telemill::MachineProfile profile = load_profile(profile_arg);
    const std::filesystem::path drive_path =
        drive_file.empty() ? ms::default_drive_file(profile) : std::filesystem::path(drive_file);
    const ms::SimDriveConfig drive = ms::load_drive_config(drive_path, profile);

    ms::CoreConfig cfg;
    cfg.machine_id = machine_id;
    cfg.servo_rate_hz = servo_rate_hz;
    cfg.status_rate_hz = status_rate_hz;
    cfg.playout_latency_s = parse_seconds(latency_arg, "--playout-latency", true);
    if (!stale_arg.empty()) cfg.stale_after_s = parse_seconds(stale_arg, "--stale-after", false);
    cfg.backlash_compensation = !no_backlash_comp;

    telemill::SteadyClock clock;
    ms::QueuedStatusSink sink;
    ms::TeeStatusSink tee(sink);
    ms::MachineSiteApp app(profile, cfg, ms::make_backend(backend, drive, clock.now()), tee, clock);

    std::shared_ptr<const telemill::Stencil> stencil;
    ms::GuardedScene guarded_scene;
    std::optional<ms::GuardedInbox> guarded;
    if (!scene.empty()) {
      guarded_scene = ms::load_guarded_scene(scene, profile, guard_tolerance_mm);
      stencil = guarded_scene.stencil;
      guarded.emplace(app.core(), *guarded_scene.guard, profile);
    }
    // What every transport delivers into: the guard when there is a part.
    telemill::MachineInbox& feed = guarded ? static_cast<telemill::MachineInbox&>(*guarded) : app.inbox();
    ms::PathMonitor monitor(profile, profile.update_period_s(), stencil);
    spdlog::info("machine site: profile {} ({}), backend {}, drive {}, servo {} Hz, status {} Hz, latency {}",
                 profile.name, profile.description, backend, drive_path.string(), servo_rate_hz, status_rate_hz,
                 cfg.playout_latency_s < 0 ? std::string("auto") : std::to_string(cfg.playout_latency_s) + " s");
    if (guarded) {
      spdlog::info(
          "machine site guards the part: every setpoint's move, and the braking after it, is checked "
          "before it plays: {}",
          guarded_scene.guard->describe());
    } else {
      spdlog::info("machine site does not guard a part (no --scene)");
    }

    std::optional<ms::CsvReplay> replay;
    telemill::MonoTime end = telemill::MonoTime{INT64_MAX};
    const telemill::MonoTime start = clock.now();
    std::uint64_t cmd_id = 1;
    auto send = [&](telemill::CommandType type, telemill::MachinePoint p = {}) {
      telemill::Command c;
      c.machine_id = machine_id;
      c.command_id = cmd_id++;
      c.type = type;
      c.p_M = p;
      app.inbox().on_command(c, clock.now());
    };
    if (!setpoints_file.empty()) {
      auto stream = ms::load_setpoint_csv(setpoints_file, machine_id);
      if (stream.empty()) throw std::runtime_error(setpoints_file + ": no setpoints");
      spdlog::info("replaying {} setpoints from {}", stream.size(), setpoints_file);
      telemill::MachinePoint home = stream.front().sp.p_M;
      if (home_at.size() == 3) home = telemill::MachinePoint(home_at[0], home_at[1], home_at[2]);
      send(telemill::CommandType::enable);
      send(telemill::CommandType::home, home);
      // The stream starts a little after the commands are through.
      for (auto& t : stream) t.rx_s += 0.1;
      replay.emplace(std::move(stream), feed, start);
      end = replay->end_time() + telemill::seconds_to_nanos(2.0 + std::max(0.0, cfg.playout_latency_s));
    }
    if (duration_s >= 0.0) end = start + telemill::seconds_to_nanos(duration_s);
    MonitorHook monitor_hook(monitor, app.core(), nullptr);
    app.set_cycle_hook(&monitor_hook);

    ms::LatencyObserver latency;
    ms::WatchedInbox watched(feed);
    std::unique_ptr<telemill::link::MachineLink> link;
    double link_opening_mono_s = -1.0;
    double link_open_mono_s = -1.0;
    if (link_kind == "dds") {
      telemill::link::LinkOptions lo;
      lo.domain_id = domain;
      lo.machine_id = machine_id;
      lo.qos_file = qos_file;
      lo.transport = telemill::link::parse_transport(transport);
      lo.impairment = telemill::link::parse_impairment_spec(impair);
      lo.impairment_layer = true;
      // The impairment layer (and so a scheduled stall) starts in between.
      link_opening_mono_s = clock.now().seconds();
      telemill::link::apply_discovery_flags(lo, peers, no_multicast, bind);
      telemill::link::apply_security_flags(lo, security_dir, identity, insecure);
      telemill::link::require_security_choice(lo);
      spdlog::info("link: {}", telemill::link::describe_security(lo));
      link = std::make_unique<telemill::link::MachineLink>(lo, watched, &latency);
      link_open_mono_s = clock.now().seconds();
      tee.attach(link.get());
      spdlog::info("link: DDS domain {}, machine id {}, {}, impairment: {}", domain, machine_id, transport,
                   telemill::link::describe(lo.impairment));
      if (!peers.empty() || no_multicast) {
        std::string list;
        for (const auto& p : peers) list += (list.empty() ? "" : ", ") + p;
        spdlog::info("link: unicast peers [{}], multicast {}{}", list, no_multicast ? "off" : "on",
                     bind.empty() ? std::string() : ", bound to " + bind);
      }
    }

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    std::atomic<bool> servo_stop{false};
    lock_memory();
    std::thread servo([&] { app.run_until(servo_stop); });
    try_realtime(servo);
    // The replay is a transport: it delivers from a thread of its own, so
    // that the guard runs there and never in the servo cycle.
    std::thread replay_thread;
    if (replay) {
      replay_thread = std::thread([&] {
        while (!servo_stop.load() && !replay->done()) {
          replay->before_cycle(clock.now());
          std::this_thread::sleep_for(std::chrono::microseconds(500));
        }
      });
    }
    RefusalLog refusal_log;

    // The logging side: never inside the servo cycle.
    telemill::MachineStatus st{};
    telemill::MachineState last_state = telemill::MachineState::disabled;
    auto last_log = clock.now();
    while (!g_stop.load() && clock.now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      log_acks(sink);
      if (guarded) refusal_log.drain(*guarded, clock.now());
      while (sink.pop_status(st)) {
        if (st.state != last_state) {
          spdlog::info("state {} (reason: {})", telemill::to_string(st.state), telemill::to_string(st.reason));
          last_state = st.state;
        }
      }
      if (clock.now() - last_log > std::chrono::seconds(1)) {
        last_log = clock.now();
        spdlog::debug("table ({:.4f}, {:.4f}, {:.4f}) mm, seq {}, depth {}, executed {}, rejected {}, steps lost {}",
                      st.table_p_M.x(), st.table_p_M.y(), st.table_p_M.z(), st.last_sequence, st.playout_depth,
                      st.counters.executed, st.counters.rejected_total, st.counters.steps_lost);
      }
    }
    servo_stop.store(true);
    if (replay_thread.joinable()) replay_thread.join();
    servo.join();
    if (guarded) refusal_log.drain(*guarded, clock.now());
    tee.attach(nullptr);
    nlohmann::json link_json = nlohmann::json::object();
    if (link) {
      link_json = ms::link_stats_json(link->stats());
      const telemill::link::RoundTripStats rt = link->round_trip();
      link_json["round_trip_ms"] = {
          {"count", rt.count}, {"p50", rt.p50_ms}, {"p99", rt.p99_ms}, {"min", rt.min_ms}, {"max", rt.max_ms}};
      link.reset();  // before the app it delivers into
      link_json["latency_ms"] = latency.json();
      link_json["first_lost_mono_s"] = watched.first_lost_mono_s();
      link_json["opened_mono_s"] = {link_opening_mono_s, link_open_mono_s};
    }
    log_acks(sink);

    const telemill::MachineStatus& fin = app.core().status();
    const ms::LoopStats& loop = app.loop_stats();
    spdlog::info(
        "final: state {} ({}), executed {}, rejected {}, holds {}, steps commanded {}, lost {}, "
        "max tracking error {:.4f} mm, cycles {}, overruns {}, worst lateness {:.1f} us",
        telemill::to_string(fin.state), telemill::to_string(fin.reason), fin.counters.executed,
        fin.counters.rejected_total, fin.counters.holds, fin.counters.steps_commanded, fin.counters.steps_lost,
        fin.max_tracking_error_mm, loop.cycles, loop.overruns, static_cast<double>(loop.max_late_ns) * 1e-3);
    const auto* sim = dynamic_cast<const ms::SimMillBackend*>(&app.backend());
    if (sim != nullptr) {
      const std::string slips = ms::sim_slip_report(*sim);
      if (!slips.empty()) spdlog::warn("simulated drive slipped:\n{}", slips);
    }
    if (!summary_file.empty()) {
      std::ofstream out(summary_file);
      if (!out) throw std::runtime_error(summary_file + ": cannot write the summary");
      nlohmann::json j =
          nlohmann::json::parse(ms::summary_json(fin, loop, app.backend().cycle_stats(), profile.name, backend));
      const ms::MonitorCounts& mc = monitor.counts();
      j["monitor"] = {{"cycles", mc.cycles},
                      {"envelope_violations", mc.envelope_violations},
                      {"limit_violations", mc.limit_violations},
                      {"stencil_violations", mc.stencil_violations},
                      {"stencil_checked", stencil != nullptr},
                      {"max_speed_ratio", mc.max_speed_ratio},
                      {"max_accel_ratio", mc.max_accel_ratio}};
      j["link"] = link_json;
      if (guarded) {
        const ms::GuardCounts gc = guarded->counts();
        j["guard"] = {{"enabled", true},
                      {"description", guarded_scene.guard->describe()},
                      {"tolerance_mm", guarded_scene.guard->tolerance_mm()},
                      {"resolution_mm", guarded_scene.guard->resolution_mm()},
                      {"checked", gc.checked},
                      {"passed", gc.passed},
                      {"refused", gc.refused},
                      {"first_points", gc.first_points},
                      {"forgotten", gc.forgotten}};
      } else {
        j["guard"] = {{"enabled", false}};
      }
      j["max_tracking_error_incl_takeup_mm"] = app.core().max_tracking_error_incl_takeup_mm();
      j["streams"] = nlohmann::json::parse(ms::streams_json(app.core()));
      if (sim != nullptr) j["sim"] = nlohmann::json::parse(ms::sim_summary_json(*sim));
      out << j.dump(2) << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
