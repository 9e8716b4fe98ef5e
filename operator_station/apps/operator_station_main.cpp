// operator_station: runs the operator station with a chosen device backend
// and scripted task against the in-process loopback mill (or, later, the
// link), records the run and draws its pictures.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "run_setup.hpp"
#include "telemill/plot/figures.hpp"

int main(int argc, char** argv) {
  using namespace telemill;
  CLI::App cli{"telemill operator station: haptic loop, analysis loop, recorder"};
  RunSpec spec;
  std::string contact = "sliding";
  std::string summary_file;
  std::string log_level = "info";
  bool plot = false;
  bool no_rt = false;
  cli.add_option("--profile", spec.machine, "machine profile (config/machines/NAME.toml)")->capture_default_str();
  cli.add_option("--device", spec.device, "haptic device profile (config/devices/NAME.toml)")->capture_default_str();
  cli.add_option("--backend", spec.backend, "device backend: sim | replay | sdk")->capture_default_str();
  cli.add_option("--replay", spec.replay_file, "trajectory file for --backend replay (CSV: t_s,p_H_x_mm,...)");
  cli.add_option("--task", spec.task, "scripted task: trace-bump, raster, hard-push, rapid, thin-wall, random, plane-scan")
      ->capture_default_str();
  cli.add_option("--scene", spec.scene, "analytic scene: plane, bump-ball, bump-flat, thin-wall (default: the task's)");
  cli.add_option("--contact", contact, "contact model: sliding | sticking")->capture_default_str();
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
  spec.lockstep = false;
  CLI11_PARSE(cli, argc, argv);
  spec.realtime_priority = !no_rt;

  spdlog::set_level(spdlog::level::from_str(log_level));
  std::unique_ptr<StationRun> run;
  try {
    spec.contact = contact_model_from_string(contact);
    if (plot && spec.record_dir.empty()) throw ConfigError("--plot: needs --record DIR");
    run = make_run(spec);
  } catch (const std::exception& e) {
    spdlog::error("operator_station: {}", e.what());
    return 2;
  }
  if (!run->path_fits_workspace) {
    spdlog::warn("task '{}' leaves the workspace of device '{}' at scale {}: the grip will meet its hard stops",
                 run->task.name, run->device.name, run->app->config().effective_scale());
  }
  spdlog::info("{} | machine {} | task {} on scene {} ({}) | {} s {}", run->app->device().describe(),
               run->machine.name, run->task.name, run->scene.name, to_string(spec.contact), run->duration_s,
               spec.lockstep ? "lock-step" : "real time");
  try {
    run->run();
  } catch (const std::exception& e) {
    spdlog::error("operator_station: {}", e.what());
    return 2;
  }
  nlohmann::json extra;
  extra["task"] = run->task.name;
  extra["scene"] = run->scene.name;
  extra["seed"] = spec.seed;
  extra["duration_s"] = run->duration_s;
  extra["loopback"] = {{"setpoints", run->mill->received()}, {"speed_violations", run->mill->speed_violations()}};
  const std::string summary = run->app->summary_json(extra.dump());
  if (!summary_file.empty()) {
    std::ofstream(summary_file) << summary << "\n";
  }
  if (run->app->recorder() != nullptr) run->app->recorder()->write_text("summary.json", summary + "\n");
  std::cout << summary << std::endl;
  spdlog::info("final: {}", run->app->display_line());
  if (plot) {
    try {
      for (const auto& f : plot::make_figures(spec.record_dir, spec.record_dir / "plots")) spdlog::info("wrote {}", f.string());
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
