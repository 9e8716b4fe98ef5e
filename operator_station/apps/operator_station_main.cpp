// operator_station: runs the operator station with a chosen device backend
// and scripted task, against the in-process loopback mill or, with
// --link dds, a machine site over DDS; records the run and draws its pictures.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "run_setup.hpp"
#include "station_edge.hpp"
#include "status_printer.hpp"
#include "telemill/link/cli.hpp"
#include "telemill/link/impairment.hpp"
#include "telemill/link/parse.hpp"
#include "telemill/link/station_link.hpp"
#include "telemill/plot/figures.hpp"

int main(int argc, char** argv) {
  using namespace telemill;
  CLI::App cli{"telemill operator station: haptic loop, analysis loop, recorder"};
  RunSpec spec;
  std::string contact = "sliding";
  std::string flat_model = "exact";
  std::string summary_file;
  std::string log_level = "info";
  bool plot = false;
  bool no_rt = false;
  std::string link_kind = "loopback";
  int domain = 0;
  std::string transport = "udp";
  std::string impair;
  std::string qos_file;
  std::string expect_delay = "0";
  bool status_line_on = false;
  bool take_control = false;
  bool secured = false;
  std::int64_t take_control_sent_ns = -1;
  std::string device_timeout = "50ms";
  // ---- discovery beyond one LAN ----
  std::vector<std::string> peers;
  bool no_multicast = false;
  std::string bind;
  std::string check_link;
  std::string security_dir, identity;
  bool insecure = false;
  cli.add_option("--profile", spec.machine, "machine profile (config/machines/NAME.toml)")->capture_default_str();
  cli.add_option("--device", spec.device, "haptic device profile (config/devices/NAME.toml)")->capture_default_str();
  cli.add_option("--backend", spec.backend, "device backend: sim | replay | sdk")->capture_default_str();
  cli.add_option("--replay", spec.replay_file, "trajectory file for --backend replay (CSV: t_s,p_H_x_mm,...)");
  cli.add_option("--task", spec.task,
                 "scripted task: trace-bump, raster, hard-push, rapid, thin-wall, random, plane-scan")
      ->capture_default_str();
  cli.add_option(
      "--scene", spec.scene,
      "plane, bump-ball, bump-flat, thin-wall, or a scene file (.toml) or bare STL part (default: the task's)");
  cli.add_option("--contact", contact, "contact model: sliding | sticking")->capture_default_str();
  cli.add_option("--flat-model", flat_model,
                 "flat end mill on the bump (bump-flat): exact, or thesis (Appendix B.2's approximation: cutting "
                 "face only)")
      ->capture_default_str();
  cli.add_option("--duration", spec.duration_s, "seconds to run (0: the task's length)")->capture_default_str();
  cli.add_option("--seed", spec.seed, "seed of the random task")->capture_default_str();
  cli.add_option("--haptic-rate-hz", spec.haptic_rate_hz, "haptic loop rate")->capture_default_str();
  cli.add_option("--analysis-rate-hz", spec.analysis_rate_hz, "analysis loop rate (0: the profile's)")
      ->capture_default_str();
  cli.add_option("--scale", spec.scale, "haptic mm per machine mm (0: the profile's)")->capture_default_str();
  cli.add_option("--stiffness", spec.stiffness_n_per_m, "coupling stiffness N/m (<0: the device's)");
  cli.add_option("--damping", spec.damping_n_s_per_m, "coupling damping N s/m (<0: the device's)");
  cli.add_flag("--lockstep", spec.lockstep, "simulated clock, deterministic, faster than real time");
  cli.add_option("--record", spec.record_dir, "directory for haptic.csv, analysis.csv, meta.json");
  cli.add_flag("--plot", plot, "draw the pictures into RECORD/plots (needs --record)");
  cli.add_option("--summary", summary_file, "write the run summary (JSON) to this file");
  cli.add_option("--machine-id", spec.machine_id, "machine id in setpoints")->capture_default_str();
  cli.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();
  cli.add_flag("--no-rt", no_rt, "do not ask for SCHED_FIFO / mlockall");
  cli.add_option("--link", link_kind, "loopback: the in-process stand-in mill; dds: a machine site over DDS")
      ->check(CLI::IsMember({"loopback", "dds"}))
      ->capture_default_str();
  cli.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  cli.add_option("--transport", transport, "DDS transport: udp or shm")->capture_default_str();
  cli.add_option("--impair", impair, "link impairment of what this side receives, e.g. delay=250ms,loss=1%");
  cli.add_option("--qos", qos_file,
                 "Fast DDS XML profiles (default: FASTRTPS_DEFAULT_PROFILES_FILE or the shipped one)");
  cli.add_option("--expect-delay", expect_delay, "one-way link delay to allow for when waiting for the machine")
      ->capture_default_str();
  cli.add_flag("--anchor-on-status", spec.anchor_on_first_status,
               "hold until the machine reports and start the virtual tool there (a restarted station)");
  cli.add_flag("--take-control", take_control,
               "take control of a machine another station drives: it holds, and this station starts where it "
               "rests (implies --anchor-on-status)");
  cli.add_flag("--status-line", status_line_on,
               "print a live status line while running (rewritten in place on a terminal; otherwise a plain "
               "line every 5 s and the last state at the end)");
  cli.add_option("--device-timeout", device_timeout,
                 "a device call blocking this long is a dead device (force zero, tool held until re-armed); "
                 "shorter stalls are the host's scheduling")
      ->capture_default_str();
  link::add_discovery_flags(cli, peers, no_multicast, bind);
  cli.add_option("--check-link", check_link,
                 "with --link dds: wait for the machine site, measure the link for this long (e.g. 10s), report, "
                 "exit; sends no command");
  link::add_security_flags(cli, security_dir, identity, insecure);
  spec.lockstep = false;
  CLI11_PARSE(cli, argc, argv);
  spec.realtime_priority = !no_rt;
  if (take_control) spec.anchor_on_first_status = true;

  // The log goes to stderr: stdout carries the status line and the summary
  // (the demo passes stdout through and keeps stderr as the station's log).
  spdlog::set_default_logger(
      std::make_shared<spdlog::logger>("", std::make_shared<spdlog::sinks::stderr_color_sink_mt>()));
  spdlog::set_level(spdlog::level::from_str(log_level));
  std::unique_ptr<StationRun> run;
  WatchedStationInbox watched;
  std::unique_ptr<link::StationLink> dds;
  std::chrono::nanoseconds delay{0};
  try {
    spec.contact = contact_model_from_string(contact);
    spec.flat_model = flat_bump_model_from_string(flat_model);
    if (plot && spec.record_dir.empty()) throw ConfigError("--plot: needs --record DIR");
    delay = link::parse_duration(expect_delay, "--expect-delay");
    spec.timing.call_fault_s = to_seconds(link::parse_duration(device_timeout, "--device-timeout"));
    if (link_kind == "dds") {
      link::LinkOptions lo;
      lo.domain_id = domain;
      secured = !insecure;
      lo.machine_id = spec.machine_id;
      lo.qos_file = qos_file;
      lo.transport = link::parse_transport(transport);
      lo.impairment = link::parse_impairment_spec(impair);
      lo.impairment_layer = true;
      link::apply_discovery_flags(lo, peers, no_multicast, bind);
      link::apply_security_flags(lo, security_dir, identity, insecure);
      link::require_security_choice(lo);
      spdlog::info("link: {}", link::describe_security(lo));
      dds = std::make_unique<link::StationLink>(lo, watched);
      spec.external_setpoints = dds.get();
      spec.external_commands = dds.get();
      spdlog::info("link: DDS domain {}, machine id {}, {}, impairment: {}", domain, spec.machine_id, transport,
                   link::describe(lo.impairment));
    }
  } catch (const std::exception& e) {
    spdlog::error("operator_station: {}", e.what());
    return 2;
  }
  if (dds) {
    // The run proper is built after the handshake below, so that the
    // operator's clock starts with the loops; a probe run checks the
    // configuration first and gives the point the machine is homed at.
    MachinePoint start_M;
    try {
      RunSpec probe = spec;
      probe.external_setpoints = nullptr;
      probe.external_commands = nullptr;
      probe.record_dir.clear();
      start_M = make_run(probe)->task.start_M;
    } catch (const std::exception& e) {
      spdlog::error("operator_station: {}", e.what());
      return 2;
    }
    // Discovery and a command round trip cross the (slow) link before the
    // task starts; the machine must be homed where the virtual tool starts.
    // A secured link authenticates first: a handshake, the key exchange and
    // secured endpoint discovery each cross it, several round trips more.
    const auto wait = std::chrono::seconds(20) + (secured ? 16 : 4) * delay;
    if (!dds->wait_for_peer(wait)) {
      spdlog::error("operator_station: no machine site {} answered on DDS domain {} within {} s", spec.machine_id,
                    domain, std::chrono::duration<double>(wait).count());
      return 3;
    }
    if (!check_link.empty()) {
      // ---- discovery beyond one LAN: a link check before any motion ----
      std::chrono::nanoseconds for_how_long{0};
      try {
        for_how_long = link::parse_duration(check_link, "--check-link");
      } catch (const std::exception& e) {
        spdlog::error("operator_station: {}", e.what());
        return 2;
      }
      std::this_thread::sleep_for(for_how_long);
      const link::RoundTripStats rt = dds->round_trip();
      const link::LinkStats ls = dds->stats();
      const bool ok = dds->peer_alive() && rt.count > 0 && ls.status_received > 0 && ls.peer_lost == 0;
      std::cout << "link check: machine site " << spec.machine_id << " on DDS domain " << domain << ": "
                << (ok ? "OK" : "NOT OK") << "; heartbeat round trip p50 " << rt.p50_ms << " ms, p99 " << rt.p99_ms
                << " ms, max " << rt.max_ms << " ms (" << rt.count << " echoes); status received " << ls.status_received
                << ", peer lost " << ls.peer_lost << " times; machine state " << to_string(watched.machine_state())
                << "; no command sent" << std::endl;
      return ok ? 0 : 3;
    }
    if (!spec.anchor_on_first_status) {
      Command c;
      c.machine_id = spec.machine_id;
      c.command_id = 1;
      c.type = CommandType::enable;
      dds->send_command(c);
      c.command_id = 2;
      c.type = CommandType::home;
      c.p_M = start_M;
      dds->send_command(c);
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10) + 4 * delay;
      while (watched.acks() < 2 && std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      if (watched.acks_accepted() < 2) {
        spdlog::error(
            "operator_station: the machine site did not accept enable and home ({} of 2 acks, {} accepted); "
            "its state is {}",
            watched.acks(), watched.acks_accepted(), to_string(watched.machine_state()));
        return 3;
      }
      spdlog::info("machine enabled and homed at ({:.3f}, {:.3f}, {:.3f}) mm", c.p_M.x(), c.p_M.y(), c.p_M.z());
    }
  }
  try {
    run = make_run(spec);
    if (dds) run->app->analysis_loop().set_own_controller_id(dds->controller_id());
    watched.attach(&run->app->inbox());
  } catch (const std::exception& e) {
    spdlog::error("operator_station: {}", e.what());
    return 2;
  }
  if (!run->path_fits_workspace) {
    spdlog::warn("task '{}' leaves the workspace of device '{}' at scale {}: the grip will meet its hard stops",
                 run->task.name, run->device.name, run->app->config().effective_scale());
  }
  spdlog::info("{} | machine {} | task {} on scene {} ({}) | {} s {}", run->app->device().describe(), run->machine.name,
               run->task.name, run->scene.name, to_string(spec.contact), run->duration_s,
               spec.lockstep ? "lock-step" : "real time");
  std::atomic<bool> running{true};
  std::thread status_printer;
  if (status_line_on && !spec.lockstep) {
    status_printer = std::thread([&] {
      const auto t0 = std::chrono::steady_clock::now();
      StatusPrinter printer(stdout, stdout_is_terminal());
      while (running.load()) {
        const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const bool alive = dds ? watched.peer_alive() && run->app->link_alive() : true;
        printer.update(el, status_line(el, run->duration_s, watched, run->app->tool_snapshot().flags, alive));
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
      }
      printer.finish();
    });
  }
  if (dds && take_control) {
    // Asked for once the loops are ready to take over: the machine holds,
    // reports itself at rest under this station's control, and the analysis
    // loop opens its first session there.
    Command c;
    c.machine_id = spec.machine_id;
    c.command_id = 1;
    c.type = CommandType::take_control;
    c.flag = true;
    take_control_sent_ns = SteadyClock().now().ns;
    dds->send_command(c);
    spdlog::info("asked machine {} for control: it holds, and this station starts where it rests", spec.machine_id);
  }
  try {
    run->run();
  } catch (const std::exception& e) {
    running.store(false);
    if (status_printer.joinable()) status_printer.join();
    spdlog::error("operator_station: {}", e.what());
    return 2;
  }
  if (dds) {
    // Stay on the link (heartbeat alive) until the machine has played out
    // what is still in flight, so it ends the stream by running dry, not by
    // declaring this station lost. The last setpoints have no later sample
    // to carry them in its history, so the last sample goes out again every
    // period meanwhile: one late or lost copy does not starve the end.
    // Done when the machine reports the last session's last setpoint
    // executed, or that session stopped at rest (a hold the station was
    // already recovering from when the task ended).
    const std::uint64_t session = run->app->analysis_loop().session();
    const std::uint64_t last = run->app->analysis_loop().last_sequence_sent();
    const auto playout = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::duration<double>(watched.playout_latency_s()));
    const auto until = std::chrono::steady_clock::now() + 2 * delay + playout + std::chrono::seconds(8);
    const auto period = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::duration<double>(1.0 / run->app->config().effective_analysis_rate_hz()));
    auto played_out = [&] {
      if (last == 0) return true;
      if (watched.session() != session) return false;
      return watched.last_sequence() >= last ||
             (watched.at_rest() && watched.machine_state() != MachineState::running);
    };
    while (!played_out() && std::chrono::steady_clock::now() < until) {
      dds->repeat_last_batch();
      std::this_thread::sleep_for(period);
    }
  }
  running.store(false);
  if (status_printer.joinable()) status_printer.join();
  nlohmann::json extra;
  extra["task"] = run->task.name;
  extra["scene"] = run->scene.name;
  extra["seed"] = spec.seed;
  extra["flat_model"] = to_string(spec.flat_model);
  extra["duration_s"] = run->duration_s;
  if (run->mill && !dds) {
    extra["loopback"] = {{"setpoints", run->mill->received()}, {"speed_violations", run->mill->speed_violations()}};
  }
  if (dds) {
    const link::LinkStats ls = dds->stats();
    extra["dds"] = {{"setpoints_sent", ls.setpoints_sent},
                    {"setpoints_dropped_local", ls.setpoints_dropped_local},
                    {"setpoints_refused_local", ls.setpoints_refused_local},
                    {"commands_refused_local", ls.commands_refused_local},
                    {"batches_repeated", ls.batches_repeated},
                    {"commands_sent", ls.commands_sent},
                    {"commands_unmatched", ls.commands_unmatched},
                    {"status_received", ls.status_received},
                    {"acks_received", ls.acks_received},
                    {"peer_lost", ls.peer_lost},
                    {"first_lost_mono_s", watched.first_lost_mono_s()},
                    {"machine_state_last_seen", std::string(to_string(watched.machine_state()))}};
    const link::RoundTripStats rt = dds->round_trip();
    extra["dds"]["round_trip_ms"] = {
        {"count", rt.count}, {"p50", rt.p50_ms}, {"p99", rt.p99_ms}, {"min", rt.min_ms}, {"max", rt.max_ms}};
    // Take-over: from the request to the machine reporting this station's
    // first session running, on this station's clock alone.
    const std::int64_t confirmed_ns = run->app->analysis_loop().stats().first_confirmed_ns;
    if (take_control_sent_ns >= 0) {
      extra["handover_s"] = confirmed_ns >= 0 ? static_cast<double>(confirmed_ns - take_control_sent_ns) * 1e-9 : -1.0;
    }
  }
  const std::string summary = run->app->summary_json(extra.dump());
  if (!summary_file.empty()) {
    std::ofstream(summary_file) << summary << "\n";
  }
  if (run->app->recorder() != nullptr) run->app->recorder()->write_text("summary.json", summary + "\n");
  if (summary_file.empty()) std::cout << summary << std::endl;
  spdlog::info("final: {}", run->app->display_line());
  if (plot) {
    try {
      for (const auto& f : plot::make_figures(spec.record_dir, spec.record_dir / "plots"))
        spdlog::info("wrote {}", f.string());
    } catch (const std::exception& e) {
      spdlog::error("plot: {}", e.what());
      return 1;
    }
  }
  std::string why;
  if (!run->app->summary_ok(&why)) {
    spdlog::error("run failed: {}", why);
    return 1;
  }
  return 0;
}
