// Bad input at run time: a device that returns NaN, stops answering, or
// reports an error; a lost link; clutch and scale commands. In every case
// the force goes to zero (or nothing jumps) and the virtual tool holds.

#include <gtest/gtest.h>

#include <cmath>

#include "closed_loop_checks.hpp"

namespace telemill::test {
namespace {

enum class Fault { nan, stale, timeout_status };

// Wraps the simulated device and misbehaves between t_on and t_off.
class FaultyDevice final : public HapticDevice {
 public:
  FaultyDevice(const Clock& clock, std::unique_ptr<SimulatedOperatorDevice> inner, Fault f, double t_on, double t_off)
      : HapticDevice(clock, inner->max_force_n(), inner->timing()),
        inner_(std::move(inner)),
        f_(f),
        on_(t_on),
        off_(t_off) {}
  std::string describe() const override { return "faulty " + inner_->describe(); }

 protected:
  Status backend_read(MonoTime now, DeviceSample& out) noexcept override {
    DeviceSample s;
    const Status st = inner_->read(now, s);
    const double t = now.seconds();
    if (t >= on_ && t < off_) {
      switch (f_) {
        case Fault::nan: s.p_H = HapticPoint(std::nan(""), 0, 0); break;
        case Fault::stale:
          s = frozen_;  // the device keeps handing back its last sample
          break;
        case Fault::timeout_status: return Status::timeout;
      }
    } else {
      frozen_ = s;
    }
    out = s;
    return st;
  }
  Status backend_write(const HapticForce& f, MonoTime now) noexcept override {
    forces_.push_back(f.norm());
    return inner_->write(f, now);
  }

 public:
  std::vector<double> forces_;  // every force written, one per haptic step

 private:
  std::unique_ptr<SimulatedOperatorDevice> inner_;
  Fault f_;
  double on_, off_;
  DeviceSample frozen_{};
};

MachinePoint frozen_point(const ToolSnapshot& t) {
  return MachinePoint(vec(t.p_M));
}

struct FaultRun {
  std::unique_ptr<StationRun> run;
  FaultyDevice* dev{nullptr};
  ContractObserver obs;
};

std::unique_ptr<FaultRun> make_fault_run(Fault f, double t_on, double t_off) {
  auto fr = std::make_unique<FaultRun>();
  RunSpec spec;
  spec.task = "trace-bump";
  FaultyDevice** out = &fr->dev;
  spec.wrap_sim = [f, t_on, t_off, out](const Clock& c, std::unique_ptr<SimulatedOperatorDevice> d) {
    auto w = std::make_unique<FaultyDevice>(c, std::move(d), f, t_on, t_off);
    w->forces_.reserve(100000);
    *out = w.get();
    return std::unique_ptr<HapticDevice>(std::move(w));
  };
  fr->run = make_run(spec, &fr->obs);
  fr->obs.bind(fr->run->machine, *fr->run->stencil);
  return fr;
}

class DeviceFaults : public testing::TestWithParam<Fault> {};

TEST_P(DeviceFaults, ForceZeroToolHoldsUntilRearmed) {
  const double t_on = 8.0, t_off = 9.0, t_rearm = 11.0;
  auto fr = make_fault_run(GetParam(), t_on, t_off);
  OperatorStationApp& app = *fr->run->app;
  app.step_to(MonoTime{static_cast<std::int64_t>(t_on * 1e9) - 1'000'000});
  const ToolSnapshot before = app.tool_snapshot();
  const std::size_t n_before = fr->dev->forces_.size();
  EXPECT_GT(fr->dev->forces_.back(), 0.1) << "the operator should be in contact before the fault";

  app.step_to(MonoTime{static_cast<std::int64_t>(t_rearm * 1e9)});
  EXPECT_TRUE(app.haptic_loop().faulted());
  EXPECT_EQ(app.display_line().rfind("DEVICE FAULT", 0), 0u) << app.display_line();
  // Force zero from the first faulty read on (the fault stays latched after
  // the device recovers at t_off, until re-armed). A device that repeats an
  // old sample is caught once the sample is stale_after_s old.
  const auto detect_steps =
      static_cast<std::size_t>(GetParam() == Fault::stale ? fr->run->spec.timing.stale_after_s * 1000.0 + 1.0 : 1.0);
  for (std::size_t i = n_before + detect_steps; i < fr->dev->forces_.size(); ++i) {
    ASSERT_EQ(fr->dev->forces_[i], 0.0) << "haptic step " << i - n_before << " after the fault";
  }
  // The tool came to rest within the braking distance and is flagged held.
  const ToolSnapshot held = app.tool_snapshot();
  const Eigen::Vector3d v = fr->run->machine.max_speed_mm_s();
  const Eigen::Vector3d a = fr->run->machine.max_accel_mm_s2();
  const double brake_mm = v.maxCoeff() * v.maxCoeff() / (2 * a.minCoeff()) + 2 * v.maxCoeff() / 30.0;
  EXPECT_LT((vec(held.p_M) - vec(before.p_M)).norm(), brake_mm);
  EXPECT_EQ(vec(held.step_M).norm(), 0.0) << "the held tool still moves";
  EXPECT_NE(held.flags & kHeld, 0u);
  std::string why;
  EXPECT_FALSE(app.summary_ok(&why));
  EXPECT_NE(why.find("device fault"), std::string::npos) << why;
  EXPECT_EQ(fr->obs.violations(), 0u) << fr->obs.violation();

  // Re-arm: the map re-anchors, so the force resumes without a kick.
  app.rearm_device();
  const std::size_t n_rearm = fr->dev->forces_.size();
  app.step_to(MonoTime{static_cast<std::int64_t>((t_rearm + 0.1) * 1e9)});
  EXPECT_FALSE(app.haptic_loop().faulted());
  ASSERT_GT(fr->dev->forces_.size(), n_rearm + 50);
  // The first forces after re-arming stay small (spring unstretched, weight only).
  double f_max = 0.0;
  for (std::size_t i = n_rearm; i < n_rearm + 40; ++i) f_max = std::max(f_max, fr->dev->forces_[i]);
  EXPECT_LT(f_max, 1.5);
  EXPECT_EQ(fr->obs.violations(), 0u) << fr->obs.violation();
}

INSTANTIATE_TEST_SUITE_P(Kinds, DeviceFaults, testing::Values(Fault::nan, Fault::stale, Fault::timeout_status));

TEST(DeviceFaults, CountersNameTheFault) {
  auto nan = make_fault_run(Fault::nan, 1.0, 2.0);
  nan->run->app->step_to(MonoTime{3'000'000'000});
  EXPECT_GT(nan->run->app->device().counters().non_finite, 0u);
  EXPECT_EQ(nan->run->app->haptic_loop().stats().last_fault, Status::non_finite_input);
  auto stale = make_fault_run(Fault::stale, 1.0, 2.0);
  stale->run->app->step_to(MonoTime{3'000'000'000});
  EXPECT_GT(stale->run->app->device().counters().timeouts, 0u);
  EXPECT_EQ(stale->run->app->haptic_loop().stats().last_fault, Status::timeout);
}

TEST(Link, LossFreezesRegainReanchorsWithoutJump) {
  ContractObserver obs;
  RunSpec spec;
  spec.task = "trace-bump";
  auto run = make_run(spec, &obs);
  obs.bind(run->machine, *run->stencil);
  OperatorStationApp& app = *run->app;
  app.step_to(MonoTime{12'000'000'000});  // on the bump, moving
  app.on_peer_alive(false, app.clock().now());
  app.step_to(MonoTime{12'050'000'000});
  const std::size_t sent = obs.setpoints().size();
  const ToolSnapshot frozen = app.tool_snapshot();
  EXPECT_NE(frozen.flags & kHeld, 0u);
  app.step_to(MonoTime{14'000'000'000});
  EXPECT_EQ(obs.setpoints().size(), sent) << "setpoints sent while the link was down";
  EXPECT_EQ(app.tool_snapshot().p_M, frozen.p_M) << "the tool moved while the link was down";
  EXPECT_EQ(app.display_line(), "LINK LOST: virtual tool held");
  const std::uint64_t session = obs.setpoints().back().session_id;
  // Starved, the loopback played out what it had and rests at the last
  // setpoint it was sent: where the tool froze.
  ASSERT_TRUE(run->mill->status().at_rest);
  const MachinePoint machine_at = run->mill->status().motor_p_M;
  EXPECT_EQ(machine_at, obs.setpoints().back().p_M);
  EXPECT_EQ(machine_at, frozen_point(frozen));

  app.on_peer_alive(true, app.clock().now());
  // Step 1 ms at a time until the analysis loop has re-anchored (a 10 Hz
  // status arrives within 0.1 s), then look at once.
  std::int64_t t = app.clock().now().ns;
  while (app.analysis_loop().stats().reanchors == 0 && t < 14'300'000'000) {
    t += 1'000'000;
    app.step_to(MonoTime{t});
  }
  ASSERT_GT(obs.setpoints().size(), sent);
  const Setpoint& first = obs.setpoints()[sent];
  EXPECT_EQ(first.session_id, session + 1);
  EXPECT_EQ(first.sequence, 1u);
  // The new stream starts exactly where the machine reported itself.
  EXPECT_EQ(first.p_M, machine_at);
  const auto& sps = obs.setpoints();
  EXPECT_NE(app.display_line().rfind("LINK LOST", 0), 0u);
  EXPECT_EQ(app.analysis_loop().stats().reanchors, 1u);
  EXPECT_EQ(app.analysis_loop().stats().holds_link, 1u);
  EXPECT_EQ(app.analysis_loop().stats().recoveries, 1u);
  EXPECT_EQ(obs.violations(), 0u) << obs.violation();
  // Re-anchored to the machine's report of where it rests, a point it was sent.
  bool found = false;
  for (std::size_t i = 0; i < sent; ++i) found = found || sps[i].p_M == first.p_M;
  EXPECT_TRUE(found) << "re-anchor point is not a position the machine was sent";
  // And the force does not jump: the grip maps onto the new tool position.
  const GripSnapshot g = app.grip_snapshot();
  const Xyz tool_H = tool_in_haptic(app.tool_snapshot());
  EXPECT_LT((vec(g.p_H) - vec(tool_H)).norm(), 0.1) << "grip and tool apart right after re-anchoring";
  app.step_to(MonoTime{20'000'000'000});
  EXPECT_EQ(obs.violations(), 0u) << obs.violation();
}

TEST(Clutch, ReHomesTheDeviceWithoutMovingTheTool) {
  ContractObserver obs;
  RunSpec spec;
  spec.task = "trace-bump";
  auto run = make_run(spec, &obs);
  obs.bind(run->machine, *run->stencil);
  OperatorStationApp& app = *run->app;
  app.step_to(MonoTime{3'000'000'000});
  app.set_clutch(true);
  app.step_to(MonoTime{4'000'000'000});  // braking is over well within 1 s
  const ToolSnapshot t0 = app.tool_snapshot();
  const GripSnapshot g0 = app.grip_snapshot();
  app.step_to(MonoTime{6'000'000'000});
  const ToolSnapshot t1 = app.tool_snapshot();
  const GripSnapshot g1 = app.grip_snapshot();
  EXPECT_TRUE(t1.clutch);
  EXPECT_GT((vec(g1.p_H) - vec(g0.p_H)).norm(), 5.0) << "the hand should keep moving";
  EXPECT_LT((vec(t1.p_M) - vec(t0.p_M)).norm(), 1e-9) << "the tool moved with the clutch held";
  // Only the grip's weight is carried while clutched.
  EXPECT_NEAR(app.device().last_force_H().z(), app.gains().buoyancy_H.z(), 1e-12);
  EXPECT_NEAR(app.device().last_force_H().x(), 0.0, 1e-12);
  app.set_clutch(false);
  app.step_to(MonoTime{6'040'000'000});
  EXPECT_LT(app.device().last_force_H().norm(), 1.5) << "releasing the clutch kicked the grip";
  app.step_to(MonoTime{12'000'000'000});
  EXPECT_GT((vec(app.tool_snapshot().p_M) - vec(t1.p_M)).norm(), 1.0) << "the tool does not follow after release";
  EXPECT_EQ(obs.violations(), 0u) << obs.violation();
}

TEST(Scale, CommandChangesScaleWithoutMovingTheTool) {
  ContractObserver obs;
  RunSpec spec;
  spec.task = "trace-bump";
  auto run = make_run(spec, &obs);
  obs.bind(run->machine, *run->stencil);
  OperatorStationApp& app = *run->app;
  app.step_to(MonoTime{3'000'000'000});
  EXPECT_DOUBLE_EQ(app.tool_snapshot().scale, 10.0);
  app.set_scale(5.0);
  app.set_scale(-1.0);  // refused, logged
  app.step_to(MonoTime{3'100'000'000});
  EXPECT_DOUBLE_EQ(app.tool_snapshot().scale, 5.0);
  EXPECT_DOUBLE_EQ(app.analysis_loop().map().scale(), 5.0);
  app.step_to(MonoTime{10'000'000'000});
  EXPECT_EQ(obs.violations(), 0u) << obs.violation();
}

}  // namespace
}  // namespace telemill::test
