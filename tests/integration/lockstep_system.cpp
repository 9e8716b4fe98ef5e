#include "lockstep_system.hpp"

#include <stdexcept>

#include "telemill/machine_site/drive_config.hpp"

namespace telemill::testing {

namespace {

// Records every setpoint on its way into the link.
class RecordingSink final : public SetpointSink {
 public:
  RecordingSink(SetpointSink& next, std::vector<Setpoint>& out) : next_(next), out_(out) {}
  void send_setpoint(const Setpoint& sp) noexcept override {
    out_.push_back(sp);
    next_.send_setpoint(sp);
  }

 private:
  SetpointSink& next_;
  std::vector<Setpoint>& out_;
};

}  // namespace

LockstepResult run_lockstep(const LockstepOptions& o) {
  LockstepResult res;

  RunSpec spec;
  spec.machine = o.machine;
  spec.task = o.task;
  spec.duration_s = o.duration_s;
  spec.seed = o.seed;
  spec.lockstep = true;
  spec.record_dir = o.record_dir;

  // The link needs the station's clock and the station needs the link: the
  // link is built on a clock reference that becomes valid once the run exists.
  struct ClockRef final : Clock {
    const Clock* c{nullptr};
    MonoTime now() const noexcept override { return c->now(); }
    void sleep_until(MonoTime) noexcept override {}
  } clock_ref;
  SimLink link(clock_ref, o.delay);
  RecordingSink recorder(link, res.sent);
  spec.external_setpoints = &recorder;
  spec.external_commands = &link;

  std::unique_ptr<StationRun> run = make_run(spec);
  clock_ref.c = &run->app->clock();
  res.station_duration_s = run->duration_s;

  const MachineProfile& profile = run->machine;
  const machine_site::SimDriveConfig drive =
      machine_site::load_drive_config(machine_site::default_drive_file(profile), profile);
  machine_site::CoreConfig cfg;
  cfg.machine_id = spec.machine_id;
  cfg.playout_latency_s = o.playout_latency_s;
  const MonoTime t0 = run->app->clock().now();
  if (o.outage_for.count() > 0) link.drop_setpoints(t0 + o.outage_at, o.outage_for);
  machine_site::MachineSiteApp machine(profile, cfg, machine_site::make_backend("sim", drive, t0), link,
                                       run->app->clock());
  link.connect(&machine.inbox(), &run->app->inbox());

  auto machine_tick = [&](MonoTime t) {
    link.deliver_due(t);
    machine.step_to(t);
    const machine_site::DriveFeedback& fb = machine.core().feedback();
    res.machine.push_back({t.ns, MachinePoint(fb.axis[0].table_mm, fb.axis[1].table_mm, fb.axis[2].table_mm),
                           machine.core().commanded_p_M()});
  };
  const double servo_hz = cfg.servo_rate_hz;
  run->app->scheduler().add("machine-site", servo_hz, t0, machine_tick);

  // The thesis zeroes the mill at a known reference: the task's start point.
  Command enable;
  enable.machine_id = spec.machine_id;
  enable.command_id = 1;
  enable.type = CommandType::enable;
  Command home = enable;
  home.command_id = 2;
  home.type = CommandType::home;
  home.p_M = run->task.start_M;
  run->app->send_machine_command(enable);
  run->app->send_machine_command(home);

  run->run();  // the station's whole task, with the machine site stepping alongside

  // The station has stopped sending; the machine still has a link delay and a
  // playout latency of stream to play out.
  const Nanos servo = seconds_to_nanos(1.0 / servo_hz);
  MonoTime t = machine.next_deadline();
  const MonoTime end = run->app->clock().now() + o.delay + seconds_to_nanos(o.playout_latency_s + 1.0);
  while (t <= end) {
    machine_tick(t);
    t = t + servo;
  }
  res.final_status = machine.core().status();
  res.station = run->app->analysis_loop().stats();
  res.setpoints_dropped = link.setpoints_dropped();
  return res;
}

}  // namespace telemill::testing
