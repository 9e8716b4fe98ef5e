// libFuzzer target: arbitrary bytes become a sequence of setpoints, commands,
// peer-liveliness changes and servo time, fed into the machine core driving
// the simulated Sherline mill. After every servo cycle the commanded path
// must be finite, inside the envelope, within v_max, and change velocity by
// no more than the contract allows (a_max T at a setpoint, a_max dt in a
// hold); the simulated table must stay finite. Any violation aborts.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "telemill/core/ports.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/machine_site/machine_core.hpp"
#include "telemill/machine_site/sim_mill.hpp"

using namespace telemill;
using namespace telemill::machine_site;

namespace {

class NullSink final : public StatusSink {
 public:
  void publish_status(const MachineStatus&) noexcept override {}
  void publish_ack(const CommandAck&) noexcept override {}
};

class Bytes {
 public:
  Bytes(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  bool empty() const { return i_ >= n_; }
  std::uint8_t u8() { return i_ < n_ ? d_[i_++] : 0; }
  template <typename T>
  T raw() {
    T v{};
    std::uint8_t buf[sizeof(T)] = {};
    for (std::size_t k = 0; k < sizeof(T); ++k) buf[k] = u8();
    std::memcpy(&v, buf, sizeof(T));
    return v;
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t i_{0};
};

[[noreturn]] void violated(const char* what, double a, double b) {
  std::fprintf(stderr, "limit violated: %s (%g vs %g)\n", what, a, b);
  std::abort();
}

const MachineProfile& profile() {
  static const MachineProfile p = machine_profile_by_name("sherline-2001");
  return p;
}
const SimDriveConfig& drive() {
  static const SimDriveConfig d = load_drive_config(default_drive_file(profile()), profile());
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  const MachineProfile& p = profile();
  CoreConfig cfg;
  cfg.playout_latency_s = 0.05 + 0.01 * (in.u8() % 20);
  SimMillBackend sim(drive(), MonoTime{0});
  NullSink sink;
  auto core = std::make_unique<MachineCore>(p, cfg, sim, sink);

  MonoTime now{0};
  std::uint64_t seq = 1;
  std::int64_t src = 0;
  const std::int64_t period_ns = seconds_to_nanos(1.0 / 30.0).count();
  MachineVec v_prev{};
  int ticks = 0;

  // Home at a fixed place first so that motion is reachable.
  Command c;
  c.machine_id = 1;
  c.type = CommandType::enable;
  core->on_command(c, now);
  c.type = CommandType::home;
  c.p_M = MachinePoint(25.0, 12.5, 12.5);
  core->on_command(c, now);

  while (!in.empty() && ticks < 3000) {
    const std::uint8_t op = in.u8();
    switch (op % 6) {
      case 0:
      case 1: {  // a plausible setpoint: near the path, small perturbations
        Setpoint sp;
        sp.machine_id = (op & 0x80) ? in.u8() : 1;
        sp.session_id = in.u8() % 4;
        const std::uint8_t dseq = in.u8();
        seq += (dseq < 240) ? 1 : static_cast<std::uint64_t>(dseq - 240);
        sp.sequence = seq;
        src += period_ns + (in.u8() < 8 ? static_cast<std::int64_t>(in.raw<std::int16_t>()) * 100000 : 0);
        sp.source_time_ns = src;
        sp.period_ns = in.u8() < 250 ? period_ns : in.raw<std::int64_t>();
        const MachinePoint here = core->commanded_p_M();
        sp.p_M =
            here + MachineVec(in.raw<std::int8_t>() * 1e-3, in.raw<std::int8_t>() * 1e-3, in.raw<std::int8_t>() * 1e-3);
        sp.spindle_rpm = in.u8() < 250 ? 0.0 : in.raw<double>();
        core->on_setpoint(sp, now + Nanos{static_cast<std::int64_t>(in.raw<std::int8_t>()) * 1000000});
        break;
      }
      case 2: {  // a setpoint of arbitrary bits
        Setpoint sp;
        sp.machine_id = in.raw<std::uint32_t>();
        sp.session_id = in.raw<std::uint64_t>();
        sp.sequence = in.raw<std::uint64_t>();
        sp.source_time_ns = in.raw<std::int64_t>();
        sp.period_ns = in.raw<std::int64_t>();
        sp.p_M = MachinePoint(in.raw<double>(), in.raw<double>(), in.raw<double>());
        sp.spindle_rpm = in.raw<double>();
        sp.spindle_on = (in.u8() & 1) != 0;
        sp.coolant_on = (in.u8() & 1) != 0;
        sp.limiter_flags = in.raw<std::uint32_t>();
        core->on_setpoint(sp, MonoTime{in.raw<std::int64_t>()});
        break;
      }
      case 3: {  // a command with arbitrary fields
        Command cmd;
        cmd.machine_id = (op & 0x80) ? in.raw<std::uint32_t>() : 1;
        cmd.command_id = in.raw<std::uint64_t>();
        cmd.type = static_cast<CommandType>(in.u8() % 12);
        cmd.flag = (in.u8() & 1) != 0;
        cmd.value = in.raw<double>();
        cmd.p_M =
            (op & 0x40) ? MachinePoint(in.raw<double>(), in.raw<double>(), in.raw<double>()) : core->commanded_p_M();
        core->on_command(cmd, now);
        break;
      }
      case 4: core->on_peer_alive((in.u8() & 1) != 0, now); break;
      default: break;
    }
    // Then some servo cycles, checking the limits after each.
    const int n = 1 + in.u8() % 40;
    for (int k = 0; k < n; ++k, ++ticks) {
      core->step(now);
      now = now + core->servo_period();
      const MachinePoint& cp = core->commanded_p_M();
      const MachineVec& cv = core->commanded_v_M();
      for (int i = 0; i < 3; ++i) {
        const AxisProfile& a = p.axis[static_cast<std::size_t>(i)];
        if (!std::isfinite(cp[i]) || !std::isfinite(cv[i])) violated("finite path", cp[i], cv[i]);
        if (cp[i] < a.min_mm - 1e-9 || cp[i] > a.max_mm + 1e-9) violated("envelope", cp[i], a.max_mm);
        if (std::fabs(cv[i]) > a.max_speed_mm_s * (1 + 1e-6) + 1e-9) violated("speed", cv[i], a.max_speed_mm_s);
        const double t = std::max(core->stream_period_s(), 1e-3);
        const double dv = std::fabs(cv[i] - v_prev[i]);
        // E-stop and faults stop the step output at once, by design.
        const bool stopped_at_once = core->state() == MachineState::estop || core->state() == MachineState::fault;
        if (stopped_at_once) continue;
        // A velocity step of a_max T at a setpoint (the contract), plus the
        // hold's own a_max dt within the same cycle.
        if (dv > a.max_accel_mm_s2 * (t + 1e-3) * (1 + 1e-6) + 1e-9)
          violated("acceleration", dv, a.max_accel_mm_s2 * t);
        const double table = core->feedback().axis[static_cast<std::size_t>(i)].table_mm;
        if (!std::isfinite(table)) violated("finite table", table, 0);
      }
      const MachineStatus& st = core->status();
      if (static_cast<int>(st.state) > static_cast<int>(MachineState::estop)) violated("state", 0, 0);
      v_prev = cv;
    }
  }
  return 0;
}
