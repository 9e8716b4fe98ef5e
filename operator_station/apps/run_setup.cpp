#include "run_setup.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "telemill/mesh/scene_file.hpp"
#include "telemill/operator_station/replay.hpp"
#include "telemill/operator_station/sdk_device.hpp"

namespace telemill {

std::unique_ptr<StationRun> make_run(const RunSpec& spec, SetpointSink* observer) {
  auto run = std::make_unique<StationRun>();
  run->spec = spec;
  run->machine = machine_profile_by_name(spec.machine);
  run->device = device_profile_by_name(spec.device);
  const std::string scene_name = spec.scene.empty() ? default_scene_for_task(spec.task) : spec.scene;
  if (is_scene_file(scene_name)) {
    if (spec.flat_model != FlatBumpModel::exact) {
      throw ConfigError("--flat-model " + to_string(spec.flat_model) +
                        ": applies to the analytic bump (bump-flat), not " + "to the scene file " + scene_name);
    }
    const mesh::MeshScene ms = mesh::load_mesh_scene(scene_name, run->machine);
    run->scene.name = ms.name;
    run->scene.tool = ms.tool;
    run->scene.plane_z_mm = ms.plane_z_mm;
    run->stencil = ms.stencil;
    // The passes cross the part (not the fixtures that hold it).
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
    for (std::size_t i = 0; i < ms.bodies.size(); ++i) {
      if (ms.body_labels[i].rfind("part", 0) != 0) continue;
      lo = lo.cwiseMin(ms.bodies[i].min_corner());
      hi = hi.cwiseMax(ms.bodies[i].max_corner());
    }
    if (!(lo.array() <= hi.array()).all())
      throw ConfigError("scene " + scene_name + ": no part to lay the task out on");
    run->task_scene =
        probed_task_scene(ms.name, ms.tool, ms.plane_z_mm, MachinePoint(lo), MachinePoint(hi), *run->stencil);
  } else {
    run->scene = analytic_scene_info(scene_name, run->machine);
    try {
      run->stencil = make_analytic_scene(run->scene, spec.flat_model);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(e.what());
    }
    run->task_scene = task_scene(run->scene);
  }

  StationConfig cfg;
  cfg.machine = run->machine;
  cfg.device = run->device;
  cfg.contact = spec.contact;
  cfg.haptic_rate_hz = spec.haptic_rate_hz;
  cfg.analysis_rate_hz = spec.analysis_rate_hz;
  cfg.scale = spec.scale;
  cfg.stiffness_n_per_m = spec.stiffness_n_per_m;
  cfg.damping_n_s_per_m = spec.damping_n_s_per_m;
  cfg.machine_id = spec.machine_id;
  cfg.record_dir = spec.record_dir;
  cfg.realtime_priority = spec.realtime_priority;
  cfg.anchor_on_first_status = spec.anchor_on_first_status;
  cfg.validate();  // before the task uses the scale

  run->task = make_task(spec.task, run->task_scene, run->machine, cfg.effective_scale(), spec.seed);
  if (!(std::isfinite(spec.duration_s) && spec.duration_s >= 0.0)) {
    throw ConfigError("duration_s: " + std::to_string(spec.duration_s) + ": must be finite and >= 0");
  }

  const HapticPoint p0_H = centred_start_H(run->task, cfg.effective_scale(), run->device);
  HandTrajectory hand_path = to_hand_path(run->task, HapticMachineMap(cfg.effective_scale()), p0_H);
  for (const auto& k : hand_path.knots()) {
    for (int i = 0; i < 3; ++i) {
      if (std::abs(k.p_H[i]) > 0.5 * run->device.workspace_mm[i]) run->path_fits_workspace = false;
    }
  }
  double task_len = hand_path.duration_s() + 0.5;

  DeviceFactory factory;
  SimulatedOperatorDevice** sim_out = &run->sim;
  if (spec.backend == "sim") {
    factory = [&, sim_out, hand_path](const Clock& clock) {
      auto d = std::make_unique<SimulatedOperatorDevice>(clock, run->device, hand_path, spec.hand, spec.dynamics,
                                                         spec.timing);
      *sim_out = d.get();
      if (spec.wrap_sim) return spec.wrap_sim(clock, std::move(d));
      return std::unique_ptr<HapticDevice>(std::move(d));
    };
  } else if (spec.backend == "replay") {
    if (spec.replay_file.empty()) throw ConfigError("replay: backend 'replay' needs a replay file");
    auto knots = load_replay(spec.replay_file);
    // The replayed grip starts where the recording starts; the task's start
    // point still places the virtual tool.
    task_len = knots.back().t_s - knots.front().t_s + 0.5;
    factory = [&, knots](const Clock& clock) {
      return std::unique_ptr<HapticDevice>(
          std::make_unique<ReplayDevice>(clock, run->device.max_force_n, knots, spec.replay_file, spec.timing));
    };
  } else if (spec.backend == "sdk") {
    factory = [&](const Clock& clock) {
      return std::unique_ptr<HapticDevice>(
          std::make_unique<SdkDevice>(clock, spec.sdk_name, run->device.max_force_n, spec.timing));
    };
  } else {
    throw ConfigError("backend: '" + spec.backend + "': must be sim, replay or sdk");
  }
  run->duration_s = spec.duration_s > 0.0 ? spec.duration_s : task_len;

  run->mill = std::make_unique<LoopbackMill>(run->machine, spec.loopback_delay_periods);
  const bool external = spec.external_setpoints != nullptr || spec.external_commands != nullptr;
  if (external && (spec.external_setpoints == nullptr || spec.external_commands == nullptr)) {
    throw ConfigError("link: external_setpoints and external_commands must be given together");
  }
  SetpointSink& setpoints = external ? *spec.external_setpoints : static_cast<SetpointSink&>(*run->mill);
  CommandSink& commands = external ? *spec.external_commands : static_cast<CommandSink&>(*run->mill);
  run->tee = std::make_unique<TeeSetpointSink>(setpoints, observer);
  run->app = std::make_unique<OperatorStationApp>(cfg, run->stencil, run->task.start_M, factory, *run->tee, commands,
                                                  spec.lockstep ? TimingMode::lockstep : TimingMode::realtime);
  if (external) return run;
  run->mill->attach(&run->app->inbox(), &run->app->clock());
  if (spec.lockstep && spec.loopback_status_hz > 0.0) {
    LoopbackMill* mill = run->mill.get();
    run->app->scheduler().add("loopback-status", spec.loopback_status_hz, run->app->clock().now(),
                              [mill](MonoTime) { mill->publish_status(); });
  }
  return run;
}

void StationRun::run() {
  if (spec.lockstep) {
    app->step_to(app->clock().now() + seconds_to_nanos(duration_s));
  } else {
    app->run_for(duration_s);
  }
  app->finish_recording(meta_json());
}

std::string StationRun::meta_json() const {
  auto p = [](const MachinePoint& q) { return nlohmann::json::array({q.x(), q.y(), q.z()}); };
  nlohmann::json j;
  j["machine"] = machine.name;
  j["device"] = device.name;
  j["device_max_force_n"] = device.max_force_n;
  j["backend"] = spec.backend;
  j["task"] = task.name;
  j["seed"] = spec.seed;
  j["contact"] = to_string(spec.contact);
  j["flat_model"] = to_string(spec.flat_model);
  j["lockstep"] = spec.lockstep;
  j["haptic_rate_hz"] = app->config().haptic_rate_hz;
  j["analysis_rate_hz"] = app->config().effective_analysis_rate_hz();
  j["scale"] = app->config().effective_scale();
  j["stiffness_n_per_mm"] = app->gains().stiffness_n_per_mm;
  j["damping_n_s_per_mm"] = app->gains().damping_n_s_per_mm;
  j["max_speed_mm_s"] = {machine.max_speed_mm_s().x(), machine.max_speed_mm_s().y(), machine.max_speed_mm_s().z()};
  j["envelope_min_M"] = p(machine.envelope_min_M());
  j["envelope_max_M"] = p(machine.envelope_max_M());
  j["scene"] = {{"name", scene.name},
                {"tool_radius_mm", scene.tool.radius_mm},
                {"tool_kind", scene.tool.kind == ToolKind::ball   ? "ball"
                              : scene.tool.kind == ToolKind::flat ? "flat"
                                                                  : "bull_nose"},
                {"plane_z_mm", scene.plane_z_mm},
                {"has_sphere", scene.has_sphere},
                {"sphere_centre_M", p(scene.sphere_centre_M)},
                {"sphere_radius_mm", scene.sphere_radius_mm},
                {"has_wall", scene.has_wall},
                {"wall_min_M", p(scene.wall_min_M)},
                {"wall_max_M", p(scene.wall_max_M)}};
  j["start_M"] = p(task.start_M);
  j["hand"] = {{"stiffness_n_per_m", spec.hand.stiffness_n_per_m},
               {"damping_n_s_per_m", spec.hand.damping_n_s_per_m},
               {"max_force_n", spec.hand.max_force_n}};
  j["device_dynamics"] = {{"mass_kg", spec.dynamics.mass_kg},
                          {"coulomb_friction_n", spec.dynamics.coulomb_friction_n},
                          {"viscous_n_s_per_m", spec.dynamics.viscous_n_s_per_m}};
  return j.dump(2);
}

}  // namespace telemill
