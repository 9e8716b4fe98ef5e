#pragma once
// Shared fixtures of the machine-site tests: a lock-step harness around
// MachineSiteApp on a SimClock, a sink that keeps acknowledgements, a
// generator of feasible setpoint streams, and the reference path
// x_virtual(t - L) the machine must follow.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "telemill/core/clock.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/machine_site/app.hpp"
#include "telemill/machine_site/drive_config.hpp"
#include "telemill/machine_site/sim_mill.hpp"

namespace telemill::machine_site::test {

inline MachineProfile sherline() {
  return machine_profile_by_name("sherline-2001");
}
inline MachineProfile router() {
  return machine_profile_by_name("hobby-router");
}
inline SimDriveConfig drive_for(const MachineProfile& p) {
  return load_drive_config(default_drive_file(p), p);
}

// Keeps acknowledgements (capacity reserved up front: no allocation in the
// cycle) and the latest status.
class KeepingSink final : public StatusSink {
 public:
  KeepingSink() { acks.reserve(1 << 16); }
  void publish_status(const MachineStatus& st) noexcept override {
    last_status = st;
    ++statuses;
  }
  void publish_ack(const CommandAck& ack) noexcept override {
    if (acks.size() < acks.capacity()) acks.push_back(ack);
  }
  std::vector<CommandAck> acks;
  MachineStatus last_status{};
  std::uint64_t statuses{0};
};

struct Delivery {
  Setpoint sp;
  MonoTime rx;
};

class Harness {
 public:
  explicit Harness(const MachineProfile& profile, CoreConfig cfg = {}, const SimDriveConfig* drive = nullptr)
      : profile_(profile), clock_(MonoTime{1'000'000'000}) {
    const SimDriveConfig d = drive ? *drive : drive_for(profile);
    app_ = std::make_unique<MachineSiteApp>(profile, cfg, make_backend("sim", d, clock_.now()), sink_, clock_);
    period_ = app_->core().servo_period();
  }

  MachineCore& core() { return app_->core(); }
  MachineInbox& inbox() { return app_->inbox(); }
  const SimMillBackend& sim() { return static_cast<const SimMillBackend&>(app_->backend()); }
  KeepingSink& sink() { return sink_; }
  MonoTime now() const { return now_; }
  Nanos period() const { return period_; }
  const MachineProfile& profile() const { return profile_; }
  const MachineCounters& counters() { return core().status().counters; }
  std::uint64_t rejected(Reason r) { return counters().rejected[static_cast<std::size_t>(r)]; }
  std::uint64_t rejected_total_except(Reason r) { return counters().rejected_total - rejected(r); }

  // One servo cycle at now, then time moves on by a period.
  void tick() {
    clock_.set(now_);
    app_->step_to(now_);
    now_ = now_ + period_;
  }
  // The host stalls the servo thread for s: the cycles due meanwhile are
  // missed, one runs late at the end, and the loop is back on its grid.
  void stall(double s) {
    now_ = now_ + seconds_to_nanos(s);
    clock_.set(now_);
    app_->step_late(now_);
    now_ = app_->next_deadline();
  }
  // One cycle that starts `late_s` after its deadline, as a loaded host
  // runs them (less than a period late: no deadline is missed).
  void tick_late(double late_s) {
    const MonoTime t = now_ + seconds_to_nanos(late_s);
    clock_.set(t);
    app_->step_late(t);
    now_ = app_->next_deadline();
  }
  void run_for(double s) {
    const MonoTime end = now_ + seconds_to_nanos(s);
    while (now_ < end) tick();
  }

  CommandAck command(CommandType type, MachinePoint p = {}, bool flag = false, double value = 0.0,
                     std::uint32_t machine_id = 0) {
    Command c;
    c.machine_id = machine_id == 0 ? core().config().machine_id : machine_id;
    c.command_id = next_cmd_++;
    c.type = type;
    c.p_M = p;
    c.flag = flag;
    c.value = value;
    const std::size_t before = sink_.acks.size();
    inbox().on_command(c, now_);
    tick();
    EXPECT_EQ(sink_.acks.size(), before + 1) << "one ack per command";
    return sink_.acks.empty() ? CommandAck{} : sink_.acks.back();
  }

  void enable_and_home(const MachinePoint& p) {
    ASSERT_TRUE(command(CommandType::enable).accepted);
    ASSERT_EQ(core().state(), MachineState::needs_home);
    ASSERT_TRUE(command(CommandType::home, p).accepted);
    ASSERT_EQ(core().state(), MachineState::ready);
  }

  // Delivers what is due at now, then ticks; calls obs after every tick.
  template <typename Obs>
  void play(const std::vector<Delivery>& d, MonoTime until, Obs&& obs) {
    std::size_t i = 0;
    while (now_ < until) {
      while (i < d.size() && d[i].rx <= now_) {
        inbox().on_setpoint(d[i].sp, d[i].rx);
        ++i;
      }
      const MonoTime t = now_;
      tick();
      obs(t);
    }
  }
  void play(const std::vector<Delivery>& d, MonoTime until) {
    play(d, until, [](MonoTime) {});
  }

 private:
  MachineProfile profile_;
  SimClock clock_;
  KeepingSink sink_;
  std::unique_ptr<MachineSiteApp> app_;
  Nanos period_{};
  MonoTime now_{1'000'000'000};
  std::uint64_t next_cmd_{1};
};

// A feasible stream by construction: per period a random acceleration within
// a_max per axis, speed clamped to v_max, braking early enough that the
// stopping distance never crosses the envelope (with a margin), so even a
// hold at full speed stays inside.
struct StreamSpec {
  std::uint32_t machine_id{1};
  std::uint64_t session{1};
  double period_s{0.0};
  double duration_s{5.0};
  std::array<double, 3> v_max{};
  std::array<double, 3> a_max{};
  std::array<double, 3> lo{};
  std::array<double, 3> hi{};
};

inline StreamSpec spec_from(const MachineProfile& p, double duration_s, double speed_scale = 1.0,
                            double accel_scale = 1.0) {
  StreamSpec s;
  s.period_s = p.update_period_s();
  s.duration_s = duration_s;
  for (std::size_t i = 0; i < 3; ++i) {
    s.v_max[i] = p.axis[i].max_speed_mm_s * speed_scale;
    s.a_max[i] = p.axis[i].max_accel_mm_s2 * accel_scale;
    const double margin = 0.05 * (p.axis[i].max_mm - p.axis[i].min_mm);
    s.lo[i] = p.axis[i].min_mm + margin;
    s.hi[i] = p.axis[i].max_mm - margin;
  }
  return s;
}

// Setpoint k (from 0) of a stream: sequence k + 1, source time src0 + k T.
inline Setpoint stream_setpoint(std::size_t k, std::int64_t period_ns, const MachinePoint& p_M,
                                std::int64_t src0_ns = 5'000'000'000, std::uint32_t machine_id = 1,
                                std::uint64_t session = 1) {
  Setpoint sp;
  sp.machine_id = machine_id;
  sp.session_id = session;
  sp.sequence = k + 1;
  sp.period_ns = period_ns;
  sp.source_time_ns = src0_ns + static_cast<std::int64_t>(k) * period_ns;
  sp.p_M = p_M;
  return sp;
}

inline std::vector<Setpoint> feasible_stream(const StreamSpec& s, const MachinePoint& start, std::mt19937_64& rng,
                                             std::int64_t src0_ns = 5'000'000'000) {
  std::vector<Setpoint> out;
  const auto n = static_cast<std::size_t>(s.duration_s / s.period_s);
  out.reserve(n + 1);
  const double t = s.period_s;
  const std::int64_t period_ns = seconds_to_nanos(t).count();
  std::array<double, 3> p{start.x(), start.y(), start.z()};
  std::array<double, 3> v{};
  std::array<double, 3> a_hold{};  // a random acceleration kept for a while: smoother, longer moves
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> keep(1, 30);
  int left = 0;
  for (std::size_t k = 0; k <= n; ++k) {
    if (k > 0) {
      if (--left <= 0) {
        for (std::size_t i = 0; i < 3; ++i) a_hold[i] = u(rng) * s.a_max[i];
        left = keep(rng);
      }
      for (std::size_t i = 0; i < 3; ++i) {
        double a = a_hold[i];
        // Brake when the stopping distance (plus two steps) reaches the edge.
        const double stop = v[i] * v[i] / (2.0 * s.a_max[i]) + 2.0 * std::fabs(v[i]) * t;
        if (v[i] > 0.0 && p[i] + stop >= s.hi[i]) a = -s.a_max[i];
        if (v[i] < 0.0 && p[i] - stop <= s.lo[i]) a = s.a_max[i];
        double vn = std::clamp(v[i] + a * t, -s.v_max[i], s.v_max[i]);
        // Never let the last step cross the edge.
        vn = std::clamp(vn, (s.lo[i] - p[i]) / t, (s.hi[i] - p[i]) / t);
        // Keep the change of velocity within a_max T even after the clamps.
        vn = std::clamp(vn, v[i] - s.a_max[i] * t, v[i] + s.a_max[i] * t);
        p[i] += vn * t;
        v[i] = vn;
      }
    }
    out.push_back(stream_setpoint(k, period_ns, MachinePoint(p[0], p[1], p[2]), src0_ns, s.machine_id, s.session));
  }
  return out;
}

// Receipt times: one link delay plus independent jitter in [0, jitter],
// delivered in order (a reliable, ordered transport).
inline std::vector<Delivery> deliver(const std::vector<Setpoint>& sps, MonoTime first_rx, double jitter_s,
                                     std::mt19937_64& rng) {
  std::vector<Delivery> d;
  d.reserve(sps.size());
  std::uniform_real_distribution<double> j(0.0, jitter_s);
  MonoTime last{INT64_MIN};
  for (const Setpoint& sp : sps) {
    MonoTime rx = first_rx + Nanos{sp.source_time_ns - sps.front().source_time_ns} + seconds_to_nanos(j(rng));
    rx = std::max(rx, last);
    last = rx;
    d.push_back({sp, rx});
  }
  return d;
}

// x_virtual(t - L) on the machine clock: setpoint k at t0 + L + (src_k - src_0).
class ReferencePath {
 public:
  ReferencePath(const std::vector<Setpoint>& sps, MonoTime t0, double latency_s) {
    for (const Setpoint& sp : sps) {
      t_.push_back(t0.ns + seconds_to_nanos(latency_s).count() + (sp.source_time_ns - sps.front().source_time_ns));
      p_.push_back(sp.p_M);
    }
  }
  MachinePoint at(MonoTime t) const {
    if (t.ns <= t_.front()) return p_.front();
    if (t.ns >= t_.back()) return p_.back();
    const auto it = std::upper_bound(t_.begin(), t_.end(), t.ns);
    const std::size_t k = static_cast<std::size_t>(it - t_.begin());
    const double f = static_cast<double>(t.ns - t_[k - 1]) / static_cast<double>(t_[k] - t_[k - 1]);
    return p_[k - 1] + (p_[k] - p_[k - 1]) * f;
  }
  MonoTime end() const { return MonoTime{t_.back()}; }

 private:
  std::vector<std::int64_t> t_;
  std::vector<MachinePoint> p_;
};

}  // namespace telemill::machine_site::test
