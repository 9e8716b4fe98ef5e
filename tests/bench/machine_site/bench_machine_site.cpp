// bench_machine_site: how fast the machine site runs.
//
//  1. The servo-rate update of the core alone (validator, playout,
//     interpolator, backlash compensation, status) with a drive that does
//     nothing: per-cycle wall time, percentiles over many cycles.
//  2. The simulated mill stepping at >= 200,000 steps/s per axis on three
//     axes (a fast machine: 2560 steps/mm at 84 mm/s), in lock-step: CPU time
//     per simulated second (CLOCK_THREAD_CPUTIME_ID) and per-cycle
//     percentiles.
//  3. The same in real time on the steady clock for a few seconds: CPU time of
//     the servo thread per wall second, i.e. the share of one core.
//
// Prints figures; asserts nothing (the machine is shared and noisy).
// Usage: bench_machine_site [seconds_of_real_time=5]

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "telemill/core/clock.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/machine_site/app.hpp"
#include "telemill/machine_site/machine_core.hpp"
#include "telemill/machine_site/sim_mill.hpp"

using namespace telemill;
using namespace telemill::machine_site;

namespace {

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}
std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class NullSink final : public StatusSink {
 public:
  void publish_status(const MachineStatus&) noexcept override {}
  void publish_ack(const CommandAck&) noexcept override {}
};

class NullDrive final : public DriveBackend {
 public:
  const char* name() const noexcept override { return "null"; }

 protected:
  Status do_read(MonoTime, DriveFeedback&) noexcept override { return Status::ok; }
  Status do_write(MonoTime, const DriveTargets&) noexcept override { return Status::ok; }
  Status do_enable(bool, MonoTime) noexcept override { return Status::ok; }
  Status do_home(const std::array<double, 3>&, MonoTime) noexcept override { return Status::ok; }
  Status do_stop_output(MonoTime) noexcept override { return Status::ok; }
};

MachineProfile fast_profile() {
  MachineProfile p;
  p.name = "bench-fast";
  p.update_rate_hz = 100.0;
  p.spindle_max_rpm = 24000.0;
  for (AxisProfile& a : p.axis) {
    a.min_mm = 0.0;
    a.max_mm = 500.0;
    a.travel_mm = 500.0;
    a.max_speed_mm_s = 86.0;
    a.max_accel_mm_s2 = 2000.0;
    a.steps_per_mm = 2560.0;  // 200 full steps x 64 microsteps on a 5 mm lead
    a.backlash_mm = 0.02;
  }
  return p;
}

SimDriveConfig fast_drive() {
  SimDriveConfig d;
  d.name = "bench-fast";
  d.source = "bench_machine_site";
  d.physics_rate_hz = 50000.0;
  for (StepperAxisParams& a : d.axis) {
    a.full_steps_per_rev = 200;
    a.microsteps = 64;
    a.holding_torque_nm = 1.2;
    a.corner_speed_rev_s = 10.0;
    a.rotor_inertia_kg_m2 = 2.6e-5;
    a.slip_damping_nm_s_per_rad = 0.04;
    a.viscous_damping_nm_s_per_rad = 1e-4;
    a.lead_mm = 5.0;
    a.moving_mass_kg = 2.0;
    a.friction_n = 20.0;
    a.screw_efficiency = 0.9;
    a.backlash_mm = 0.02;
  }
  return d;
}

// Back and forth over [100, 400] mm on all three axes at 84 mm/s, feasible
// for the fast profile, generated on the fly before each cycle.
class Shuttle final : public CycleHook {
 public:
  Shuttle(MachineInbox& inbox, MonoTime start, double period_s) : inbox_(inbox), t_(start), period_s_(period_s) {}
  void before_cycle(MonoTime now) noexcept override {
    while (t_ <= now) {
      Setpoint sp;
      sp.machine_id = 1;
      sp.session_id = 1;
      sp.sequence = ++seq_;
      sp.period_ns = seconds_to_nanos(period_s_).count();
      sp.source_time_ns = static_cast<std::int64_t>(seq_) * sp.period_ns;
      const double a = 1900.0;
      const double v_target = dir_ * 84.0;
      double vn = v_ + std::clamp(v_target - v_, -a * period_s_, a * period_s_);
      const double stop = vn * vn / (2 * a) + 2 * std::fabs(vn) * period_s_;
      if (dir_ > 0 && x_ + stop >= 400.0) dir_ = -1;
      if (dir_ < 0 && x_ - stop <= 100.0) dir_ = 1;
      if (seq_ > 1) {
        v_ = vn;
        x_ += v_ * period_s_;
      }
      sp.p_M = MachinePoint(x_, x_, x_);
      inbox_.on_setpoint(sp, t_);
      t_ = t_ + seconds_to_nanos(period_s_);
    }
  }

 private:
  MachineInbox& inbox_;
  MonoTime t_;
  double period_s_;
  std::uint64_t seq_{0};
  double x_{100.0};
  double v_{0.0};
  int dir_{1};
};

void home(MachineCore& core, MonoTime t) {
  Command c;
  c.machine_id = 1;
  c.type = CommandType::enable;
  core.on_command(c, t);
  c.type = CommandType::home;
  c.p_M = MachinePoint(100.0, 100.0, 100.0);
  core.on_command(c, t);
}

void print_percentiles(const char* what, std::vector<double>& us) {
  std::sort(us.begin(), us.end());
  auto pct = [&](double q) { return us[static_cast<std::size_t>(q * static_cast<double>(us.size() - 1))]; };
  std::printf("%-44s n=%zu  p50 %.2f us  p90 %.2f us  p99 %.2f us  p99.9 %.2f us  max %.2f us\n", what, us.size(),
              pct(0.5), pct(0.9), pct(0.99), pct(0.999), us.back());
}

void bench_core_update() {
  const MachineProfile p = fast_profile();
  NullDrive drive;
  NullSink sink;
  MachineCore core(p, CoreConfig{}, drive, sink);
  Shuttle shuttle(core, MonoTime{0}, 0.01);
  MonoTime t{0};
  home(core, t);
  const int n = 200000;
  std::vector<double> us;
  us.reserve(n);
  for (int k = 0; k < n; ++k) {
    shuttle.before_cycle(t);
    const std::int64_t a = mono_ns();
    core.step(t);
    us.push_back(static_cast<double>(mono_ns() - a) * 1e-3);
    t = t + core.servo_period();
  }
  std::printf("core state at end: %s, executed %llu setpoints\n", std::string(to_string(core.state())).c_str(),
              static_cast<unsigned long long>(core.status().counters.executed));
  print_percentiles("servo-rate update, core only (1 kHz)", us);
}

void bench_sim_lockstep() {
  const MachineProfile p = fast_profile();
  SimClock clock(MonoTime{0});
  NullSink sink;
  MachineSiteApp app(p, CoreConfig{}, make_backend("sim", fast_drive(), clock.now()), sink, clock);
  Shuttle shuttle(app.inbox(), MonoTime{0}, 0.01);
  app.set_cycle_hook(&shuttle);
  home(app.core(), clock.now());
  const double sim_s = 10.0;
  const int n = static_cast<int>(sim_s * 1000);
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(n));
  const auto& sim = static_cast<const SimMillBackend&>(app.backend());
  std::uint64_t prev_steps = 0;
  int ms_above = 0;
  double peak = 0.0;
  const double cpu0 = thread_cpu_s();
  for (int k = 0; k < n; ++k) {
    const MonoTime t = MonoTime{0} + Nanos{static_cast<std::int64_t>(k) * 1'000'000};
    const std::int64_t a = mono_ns();
    app.step_to(t);
    us.push_back(static_cast<double>(mono_ns() - a) * 1e-3);
    const std::uint64_t s = sim.axis(0).steps_commanded();
    const double rate = static_cast<double>(s - prev_steps) * 1000.0;
    peak = std::max(peak, rate);
    if (rate >= 200000.0) ++ms_above;
    prev_steps = s;
  }
  const double cpu = thread_cpu_s() - cpu0;
  std::printf("lock-step: peak %.0f steps/s per axis, >= 200,000 steps/s in %.0f %% of the milliseconds\n", peak,
              100.0 * ms_above / n);
  const MachineStatus& st = app.core().status();
  std::printf(
      "lock-step %.0f simulated s: state %s, steps/s per axis %.0f / %.0f / %.0f (moving average), "
      "steps lost %llu\n",
      sim_s, std::string(to_string(st.state)).c_str(), static_cast<double>(sim.axis(0).steps_commanded()) / sim_s,
      static_cast<double>(sim.axis(1).steps_commanded()) / sim_s,
      static_cast<double>(sim.axis(2).steps_commanded()) / sim_s,
      static_cast<unsigned long long>(st.counters.steps_lost));
  std::printf("lock-step: CPU %.3f s per simulated second (%.1f %% of one core in real time)\n", cpu / sim_s,
              100.0 * cpu / sim_s);
  print_percentiles("servo cycle with 3-axis physics (50 kHz)", us);
}

void bench_sim_realtime(double seconds) {
  const MachineProfile p = fast_profile();
  SteadyClock clock;
  NullSink sink;
  // On a shared host a late cycle makes the step generator catch up in a
  // burst, which can pull the motor out; keep running to measure the CPU.
  CoreConfig cfg;
  cfg.fault_on_lost_steps = false;
  MachineSiteApp app(p, cfg, make_backend("sim", fast_drive(), clock.now()), sink, clock);
  Shuttle shuttle(app.inbox(), clock.now(), 0.01);
  app.set_cycle_hook(&shuttle);
  home(app.core(), clock.now());
  sched_param sp{};
  sp.sched_priority = 80;
  const bool fifo = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  std::printf("real time: %s\n", fifo ? "SCHED_FIFO priority 80" : "SCHED_FIFO not permitted, normal scheduling");
  const double cpu0 = thread_cpu_s();
  const std::int64_t w0 = mono_ns();
  app.run_for(seconds_to_nanos(seconds));
  const double cpu = thread_cpu_s() - cpu0;
  const double wall = static_cast<double>(mono_ns() - w0) * 1e-9;
  const auto& sim = static_cast<const SimMillBackend&>(app.backend());
  const LoopStats& ls = app.loop_stats();
  std::printf(
      "real time %.1f s (state %s): %llu cycles, %llu overruns, worst start lateness %.0f us, steps commanded %llu / "
      "%llu "
      "/ %llu, lost %llu\n",
      wall, std::string(to_string(app.core().state())).c_str(), static_cast<unsigned long long>(ls.cycles),
      static_cast<unsigned long long>(ls.overruns), static_cast<double>(ls.max_late_ns) * 1e-3,
      static_cast<unsigned long long>(sim.axis(0).steps_commanded()),
      static_cast<unsigned long long>(sim.axis(1).steps_commanded()),
      static_cast<unsigned long long>(sim.axis(2).steps_commanded()),
      static_cast<unsigned long long>(app.core().status().counters.steps_lost));
  std::printf("real time: servo thread CPU %.3f s over %.3f s wall = %.1f %% of one core\n", cpu, wall,
              100.0 * cpu / wall);
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5.0;
  if (argc > 1) seconds = std::atof(argv[1]);
  if (!(seconds > 0.0)) seconds = 5.0;
  std::printf("bench_machine_site: fast profile 2560 steps/mm, cruise 84 mm/s = 215,040 steps/s per axis\n");
  bench_core_update();
  bench_sim_lockstep();
  bench_sim_realtime(seconds);
  return 0;
}
