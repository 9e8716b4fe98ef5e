// The simulated stepper mill on its own: drive files are validated with
// errors naming file and key; the motor follows moves within its pull-out
// torque and slips by whole electrical periods (4 full steps) beyond it; the
// backlash gap delays the table on a reversal.

#include "support.hpp"

namespace telemill::machine_site::test {
namespace {

const char* kGood = R"(
[drive]
physics_rate_hz = 50000
[motor]
full_steps_per_rev = 200
microsteps = 4
holding_torque_nm = 0.7
corner_speed_rev_s = 2.0
rotor_inertia_kg_m2 = 1.8e-5
slip_damping_nm_s_per_rad = 0.025
viscous_damping_nm_s_per_rad = 1.0e-4
[axis.x]
lead_mm = 1.27
moving_mass_kg = 4.0
friction_n = 30.0
screw_efficiency = 0.35
[axis.y]
lead_mm = 1.27
moving_mass_kg = 6.0
friction_n = 40.0
screw_efficiency = 0.35
[axis.z]
lead_mm = 1.27
moving_mass_kg = 7.0
friction_n = 60.0
screw_efficiency = 0.35
)";

std::string error_of(const std::string& text) {
  try {
    parse_drive_config(text, "test.toml", sherline());
  } catch (const DriveConfigError& e) {
    return e.what();
  }
  return "";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  if (at == std::string::npos) ADD_FAILURE() << "fixture lacks " << from;
  return s.replace(at, from.size(), to);
}

TEST(DriveConfig, ShippedFilesLoad) {
  const SimDriveConfig s = drive_for(sherline());
  EXPECT_NEAR(s.axis[0].steps_per_mm(), 16000.0 / 25.4, 1e-9);
  EXPECT_DOUBLE_EQ(s.axis[1].backlash_mm, 0.05);
  const SimDriveConfig r = drive_for(router());
  EXPECT_DOUBLE_EQ(r.axis[2].steps_per_mm(), 400.0);
}

TEST(DriveConfig, BacklashDefaultsToTheProfile) {
  const SimDriveConfig c = parse_drive_config(kGood, "test.toml", sherline());
  EXPECT_DOUBLE_EQ(c.axis[0].backlash_mm, 0.125);
  EXPECT_DOUBLE_EQ(c.axis[1].backlash_mm, 0.05);
}

TEST(DriveConfig, ErrorsNameFileAndKey) {
  // A motor value given once under [motor] is named as written there.
  EXPECT_EQ(error_of(replace(kGood, "holding_torque_nm = 0.7", "holding_torque_nm = -1")),
            "test.toml: motor.holding_torque_nm: must be > 0");
  EXPECT_EQ(error_of(replace(kGood, "microsteps = 4", "microsteps = 3")),
            "test.toml: motor.microsteps: must be a power of two in [1, 256]");
  EXPECT_EQ(error_of(replace(kGood, "microsteps = 4", "microsteps = 2.5")),
            "test.toml: motor.microsteps: must be a positive integer");
  // ... and one an axis overrides, under that axis.
  EXPECT_EQ(error_of(replace(kGood, "[axis.y]\nlead_mm = 1.27", "[axis.y]\nholding_torque_nm = 0\nlead_mm = 1.27")),
            "test.toml: axis.y.holding_torque_nm: must be > 0");
  EXPECT_EQ(error_of(replace(kGood, "[axis.y]\nlead_mm = 1.27\nmoving_mass_kg = 6.0\n", "[axis.y]\nlead_mm = 1.27\n")),
            "test.toml: axis.y.moving_mass_kg: missing (a number is required, here or in [motor])");
  EXPECT_NE(error_of(replace(kGood, "[axis.z]\nlead_mm = 1.27", "[axis.z]\nlead_mm = 2.0"))
                .find("test.toml: axis.z.lead_mm: motor.full_steps_per_rev x motor.microsteps / axis.z.lead_mm = "
                      "200 x 4 / 2 = 400 steps/mm, but machine profile 'sherline-2001' says steps_per_mm = 629.921"),
            std::string::npos);
  // The profile is the one figure of the step: a drive a rounding away from
  // it (the table's 640 steps/mm) is refused, naming both and the distance.
  MachineProfile rounded = sherline();
  for (auto& a : rounded.axis) a.steps_per_mm = 640.0;
  std::string rounded_error;
  try {
    parse_drive_config(kGood, "test.toml", rounded);
  } catch (const DriveConfigError& e) {
    rounded_error = e.what();
  }
  EXPECT_NE(rounded_error.find("= 629.921 steps/mm, but machine profile 'sherline-2001' says steps_per_mm = 640: "
                               "2217.32 steps apart over the axis's 220 mm of travel"),
            std::string::npos)
      << rounded_error;
  // Half a step over the travel is the bound: just inside it loads.
  MachineProfile close = sherline();
  close.axis[0].steps_per_mm = 16000.0 / 25.4 + 0.4 / close.axis[0].travel_mm;
  EXPECT_NO_THROW(parse_drive_config(kGood, "test.toml", close));
  close.axis[0].steps_per_mm = 16000.0 / 25.4 + 0.6 / close.axis[0].travel_mm;
  EXPECT_THROW(parse_drive_config(kGood, "test.toml", close), DriveConfigError);
  EXPECT_EQ(error_of(replace(kGood, "friction_n = 30.0", "friction_n = 30.0\nfriction = 3")),
            "test.toml: axis.x.friction: unknown key");
  EXPECT_EQ(error_of(replace(kGood, "physics_rate_hz = 50000", "physics_rate_hz = 2000"))
                .find("test.toml: drive.physics_rate_hz: too low"),
            0u);
  EXPECT_EQ(error_of(replace(kGood, "screw_efficiency = 0.35\n[axis.y]", "screw_efficiency = 1.5\n[axis.y]")),
            "test.toml: axis.x.screw_efficiency: must be in (0, 1]");
  EXPECT_EQ(error_of("[drive\n").find("test.toml: (syntax, line 1)"), 0u);
  EXPECT_THROW(load_drive_config("no/such/file.toml", sherline()), DriveConfigError);
}

// One axis driven directly: a ramp to `speed` and back to rest at `accel`.
struct AxisRun {
  std::uint64_t commanded{0};
  std::uint64_t lost{0};
  double final_error_mm{0.0};
};

AxisRun ramp(const StepperAxisParams& p, double speed_mm_s, double accel_mm_s2, double cruise_s) {
  StepperAxisSim ax(p);
  ax.set_powered(true);
  ax.home(0.0);
  const double dt_servo = 1e-3;
  const double dt_phys = 2e-5;
  double x = 0.0;
  double v = 0.0;
  double t = 0.0;
  const double t_acc = speed_mm_s / accel_mm_s2;
  const double total = 2 * t_acc + cruise_s + 0.5;
  while (t < total) {
    const double tn = t + dt_servo;
    const double a =
        tn < t_acc ? accel_mm_s2 : (tn < t_acc + cruise_s ? 0.0 : (tn < 2 * t_acc + cruise_s ? -accel_mm_s2 : 0.0));
    v = std::max(0.0, v + a * dt_servo);
    x += v * dt_servo;
    ax.command(t, x, tn);
    for (int k = 0; k < 50; ++k) ax.advance(t + (k + 1) * dt_phys, dt_phys);
    t = tn;
  }
  return {ax.steps_commanded(), ax.steps_lost(), std::fabs(ax.table_mm() - (x - 0.5 * p.backlash_mm))};
}

TEST(StepperSim, FollowsWithinPullOutTorque) {
  const StepperAxisParams p = drive_for(sherline()).axis[0];
  const AxisRun r = ramp(p, 5.0, 100.0, 1.0);  // well beyond the profile, within the motor
  EXPECT_GT(r.commanded, 3000u);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_LT(r.final_error_mm, 1.0 / 630.0);
}

TEST(StepperSim, LosesWholeElectricalPeriodsBeyondIt) {
  const StepperAxisParams p = drive_for(sherline()).axis[0];
  const AxisRun r = ramp(p, 40.0, 2000.0, 0.5);
  EXPECT_GT(r.lost, 0u);
  EXPECT_EQ(r.lost % 16, 0u) << "slips come in periods of 4 full steps (16 microsteps)";
  EXPECT_GT(r.final_error_mm, 16.0 / 630.0);
}

TEST(StepperSim, PullOutSpeedFallsWithTorque) {
  // A weaker motor loses steps at a speed the stronger one follows.
  StepperAxisParams p = drive_for(sherline()).axis[0];
  EXPECT_EQ(ramp(p, 12.0, 300.0, 0.5).lost, 0u);
  p.holding_torque_nm *= 0.1;
  p.slip_damping_nm_s_per_rad *= 0.1;
  EXPECT_GT(ramp(p, 12.0, 300.0, 0.5).lost, 0u);
}

TEST(StepperSim, BacklashDelaysTheTableOnReversal) {
  const StepperAxisParams p = drive_for(sherline()).axis[0];  // 0.125 mm gap
  StepperAxisSim ax(p);
  ax.set_powered(true);
  ax.home(1.0);
  EXPECT_NEAR(ax.table_mm(), 1.0 - 0.0625, 1e-12);
  double t = 0.0;
  auto move_to = [&](double target, double seconds) {
    const int n = static_cast<int>(seconds * 1000);
    const double from = ax.motor_mm();
    for (int k = 1; k <= n; ++k) {
      ax.command(t, from + (target - from) * k / n, t + 1e-3);
      for (int j = 0; j < 50; ++j) ax.advance(t + (j + 1) * 2e-5, 2e-5);
      t += 1e-3;
    }
    for (int k = 0; k < 200; ++k) {  // at rest: the target repeated every period
      ax.command(t, target, t + 1e-3);
      for (int j = 0; j < 50; ++j) ax.advance(t + (j + 1) * 2e-5, 2e-5);
      t += 1e-3;
    }
  };
  move_to(2.0, 1.0);
  EXPECT_NEAR(ax.table_mm(), 2.0 - 0.0625, 3e-3);
  move_to(1.95, 0.2);  // back by less than the gap: the table stays
  EXPECT_NEAR(ax.table_mm(), 2.0 - 0.0625, 3e-3);
  move_to(1.5, 1.0);  // through the gap: the table now trails by half a gap on the other side
  EXPECT_NEAR(ax.table_mm(), 1.5 + 0.0625, 3e-3);
  EXPECT_EQ(ax.steps_lost(), 0u);
}

TEST(StepperSim, LateUpdateCoastsThenStops) {
  // Servo updates stop arriving mid-move: the generator keeps its rate for
  // kCoastS (no dead stop and burst), then stops.
  const StepperAxisParams p = drive_for(sherline()).axis[0];
  StepperAxisSim ax(p);
  ax.set_powered(true);
  ax.home(0.0);
  double t = 0.0;
  for (int k = 1; k <= 100; ++k) {  // 0.5 mm/s
    ax.command(t, 0.0005 * k, t + 1e-3);
    for (int j = 0; j < 50; ++j) ax.advance(t + (j + 1) * 2e-5, 2e-5);
    t += 1e-3;
  }
  const double at_last = ax.motor_mm();
  const int idle = static_cast<int>((StepperAxisSim::kCoastS + 0.1) / 2e-5);  // updates stop for longer than the coast
  for (int j = 0; j < idle; ++j) ax.advance(t + (j + 1) * 2e-5, 2e-5);
  EXPECT_NEAR(ax.motor_mm() - at_last, 0.5 * StepperAxisSim::kCoastS, 2.0 / 630.0);
  EXPECT_EQ(ax.steps_lost(), 0u);
}

TEST(StepperSim, UnpoweredMotorDoesNotStep) {
  const StepperAxisParams p = drive_for(sherline()).axis[0];
  StepperAxisSim ax(p);
  ax.home(0.0);
  ax.command(0.0, 1.0, 0.1);
  for (int j = 0; j < 10000; ++j) ax.advance((j + 1) * 2e-5, 2e-5);
  EXPECT_NEAR(ax.rotor_mm(), 0.0, 1e-9) << "no torque, no motion";
  EXPECT_GT(ax.steps_lost(), 0u) << "the pulses went nowhere";
}

}  // namespace
}  // namespace telemill::machine_site::test
