// Profile loading: the shipped profiles parse with the thesis's numbers, and
// each kind of defect is refused with a message naming the file and key.

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "telemill/core/profile.hpp"

namespace telemill {
namespace {

TEST(CoreProfile, SherlineMatchesThesisTable41) {
  const MachineProfile p = machine_profile_by_name("sherline-2001");
  EXPECT_EQ(p.name, "sherline-2001");
  EXPECT_DOUBLE_EQ(p.update_rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(p.haptic_scale, 10.0);
  EXPECT_DOUBLE_EQ(p.spindle_max_rpm, 2800.0);
  const double backlash[3] = {0.125, 0.05, 0.125};
  const double envelope[3] = {50.0, 25.0, 25.0};
  const double travel[3] = {220.0, 120.0, 160.0};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(p.axis[i].max_speed_mm_s, 1.4);
    EXPECT_DOUBLE_EQ(p.axis[i].steps_per_mm, 16000.0 / 25.4);  // 16,000 steps/in; the table rounds to 640
    EXPECT_DOUBLE_EQ(p.axis[i].backlash_mm, backlash[i]);
    EXPECT_DOUBLE_EQ(p.axis[i].max_mm - p.axis[i].min_mm, envelope[i]);
    EXPECT_DOUBLE_EQ(p.axis[i].travel_mm, travel[i]);
    EXPECT_GT(p.axis[i].max_accel_mm_s2, 0.0);
  }
  // About 0.05 mm per update, as the thesis says.
  EXPECT_NEAR(p.axis[0].max_speed_mm_s * p.update_period_s(), 0.0467, 1e-4);
}

TEST(CoreProfile, HobbyRouterIsFaster) {
  const MachineProfile p = machine_profile_by_name("hobby-router");
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_GE(p.axis[i].max_speed_mm_s, 10.0);
    EXPECT_GE(p.axis[i].max_accel_mm_s2, 100.0);
  }
  // One step is longer than the 0.2 mm wall is thick.
  EXPECT_GT(p.axis[0].max_speed_mm_s * p.update_period_s(), 0.2);
}

TEST(CoreProfile, EnvelopeHelpers) {
  const MachineProfile p = machine_profile_by_name("sherline-2001");
  EXPECT_TRUE(p.inside_envelope(MachinePoint(1, 1, 1)));
  EXPECT_TRUE(p.inside_envelope(MachinePoint(50, 25, 25)));
  EXPECT_FALSE(p.inside_envelope(MachinePoint(50.001, 1, 1)));
  EXPECT_TRUE(p.inside_envelope(MachinePoint(50.001, 1, 1), 0.01));
  EXPECT_FALSE(p.inside_envelope(MachinePoint(std::nan(""), 1, 1)));
  EXPECT_EQ(p.max_speed_mm_s(), Eigen::Vector3d(1.4, 1.4, 1.4));
}

TEST(CoreProfile, AllDevicesLoad) {
  struct Expect {
    const char* name;
    double force, stiffness;
  };
  const Expect devices[] = {{"touch", 3.3, 400},
                            {"phantom-desktop", 7.9, 1000},
                            {"falcon", 8, 3000},
                            {"sigma7", 12, 4000},
                            {"suzuki-2001", 5, 500}};
  for (const auto& e : devices) {
    const DeviceProfile d = device_profile_by_name(e.name);
    EXPECT_EQ(d.name, e.name);
    EXPECT_DOUBLE_EQ(d.max_force_n, e.force);
    EXPECT_DOUBLE_EQ(d.max_stiffness_n_per_m, e.stiffness);
    EXPECT_TRUE((d.workspace_mm.array() > 0).all());
  }
  EXPECT_DOUBLE_EQ(device_profile_by_name("touch").max_damping_n_s_per_m, 4.0);
  EXPECT_DOUBLE_EQ(device_profile_by_name("falcon").max_damping_n_s_per_m, 20.0);
  EXPECT_DOUBLE_EQ(device_profile_by_name("sigma7").max_damping_n_s_per_m, 30.0);
}

const char* kGoodMachine = R"(
name = "m"
update_rate_hz = 30
haptic_scale = 10.0
spindle_max_rpm = 1000.0
[axis.x]
min_mm = 0.0
max_mm = 10.0
travel_mm = 20.0
max_speed_mm_s = 1.0
max_accel_mm_s2 = 10.0
steps_per_mm = 100.0
backlash_mm = 0.0
[axis.y]
min_mm = 0.0
max_mm = 10.0
travel_mm = 20.0
max_speed_mm_s = 1.0
max_accel_mm_s2 = 10.0
steps_per_mm = 100.0
backlash_mm = 0.0
[axis.z]
min_mm = 0.0
max_mm = 10.0
travel_mm = 20.0
max_speed_mm_s = 1.0
max_accel_mm_s2 = 10.0
steps_per_mm = 100.0
backlash_mm = 0.0
)";

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// Expects a ProfileError whose message starts "<source>: <key>:".
void expect_error(const std::string& text, const std::string& key, const std::string& also = "") {
  try {
    parse_machine_profile(text, "bad.toml");
    ADD_FAILURE() << "no error for key " << key;
  } catch (const ProfileError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("bad.toml: " + key + ":", 0), 0u) << msg;
    if (!also.empty()) {
      EXPECT_NE(msg.find(also), std::string::npos) << msg;
    }
  }
}

TEST(CoreProfile, GoodTextParses) {
  const MachineProfile p = parse_machine_profile(kGoodMachine, "good.toml");
  EXPECT_EQ(p.name, "m");
  EXPECT_DOUBLE_EQ(p.update_rate_hz, 30.0);  // an integer is accepted as a number
}

TEST(CoreProfile, MalformedMachineProfilesNameTheKey) {
  const std::string g = kGoodMachine;
  expect_error(replace(g, "haptic_scale = 10.0", "haptic_scale = 10.0\nhaptic_scael = 3"), "haptic_scael",
               "unknown key");
  expect_error(replace(g, "backlash_mm = 0.0\n[axis.y]", "backlash_mm = 0.0\nbacklsh_mm = 1\n[axis.y]"),
               "axis.x.backlsh_mm", "unknown key");
  expect_error(replace(g, "[axis.z]", "[axis.w]\nmin_mm = 1\n[axis.z]"), "axis.w", "unknown key");
  // min >= max
  expect_error(replace(g,
                       "max_mm = 10.0\ntravel_mm = 20.0\nmax_speed_mm_s = 1.0\nmax_accel_mm_s2 = 10.0\n"
                       "steps_per_mm = 100.0\nbacklash_mm = 0.0\n[axis.z]",
                       "max_mm = -1.0\ntravel_mm = 20.0\nmax_speed_mm_s = 1.0\nmax_accel_mm_s2 = 10.0\n"
                       "steps_per_mm = 100.0\nbacklash_mm = 0.0\n[axis.z]"),
               "axis.y.max_mm", "greater than min_mm");
  expect_error(replace(g, "max_speed_mm_s = 1.0", "max_speed_mm_s = 0.0"), "axis.x.max_speed_mm_s", "(0,");
  expect_error(replace(g, "max_accel_mm_s2 = 10.0", "max_accel_mm_s2 = -5"), "axis.x.max_accel_mm_s2");
  expect_error(replace(g, "steps_per_mm = 100.0", "steps_per_mm = nan"), "axis.x.steps_per_mm", "finite");
  expect_error(replace(g, "backlash_mm = 0.0", "backlash_mm = -0.1"), "axis.x.backlash_mm");
  expect_error(replace(g, "update_rate_hz = 30", "update_rate_hz = 0"), "update_rate_hz");
  expect_error(replace(g, "update_rate_hz = 30", "update_rate_hz = \"fast\""), "update_rate_hz", "number");
  expect_error(replace(g, "haptic_scale = 10.0\n", ""), "haptic_scale", "missing");
  expect_error(replace(g, "name = \"m\"", "name = \"\""), "name", "empty");
  expect_error(replace(g, "travel_mm = 20.0", "travel_mm = 5.0"), "axis.x.travel_mm", "exceeds");
  expect_error(replace(g, "spindle_max_rpm = 1000.0", "spindle_max_rpm = -1.0"), "spindle_max_rpm");
  expect_error(replace(g,
                       "min_mm = 0.0\nmax_mm = 10.0\ntravel_mm = 20.0\nmax_speed_mm_s = 1.0\n"
                       "max_accel_mm_s2 = 10.0\nsteps_per_mm = 100.0\nbacklash_mm = 0.0\n",
                       ""),
               "axis.x.min_mm", "missing");
}

TEST(CoreProfile, SyntaxErrorNamesFileAndLine) {
  try {
    parse_machine_profile("name = \"x\"\nupdate_rate_hz = = 3\n", "broken.toml");
    FAIL();
  } catch (const ProfileError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("broken.toml: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("line 2"), std::string::npos) << msg;
  }
}

const char* kGoodDevice = R"(
name = "d"
max_force_n = 5.0
max_stiffness_n_per_m = 500.0
max_damping_n_s_per_m = 2.0
workspace_mm = [100, 100.0, 80]
grip_weight_n = 0.5
)";

void expect_device_error(const std::string& text, const std::string& key, const std::string& also = "") {
  try {
    parse_device_profile(text, "dev.toml");
    ADD_FAILURE() << "no error for key " << key;
  } catch (const ProfileError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("dev.toml: " + key + ":", 0), 0u) << msg;
    if (!also.empty()) {
      EXPECT_NE(msg.find(also), std::string::npos) << msg;
    }
  }
}

TEST(CoreProfile, MalformedDeviceProfilesNameTheKey) {
  const std::string g = kGoodDevice;
  EXPECT_NO_THROW(parse_device_profile(g, "dev.toml"));
  expect_device_error(replace(g, "max_force_n = 5.0", "max_force_n = 0"), "max_force_n");
  expect_device_error(replace(g, "max_stiffness_n_per_m = 500.0", "max_stiffness_n_per_m = -1"),
                      "max_stiffness_n_per_m");
  expect_device_error(replace(g, "[100, 100.0, 80]", "[100, 100]"), "workspace_mm", "3 numbers");
  expect_device_error(replace(g, "[100, 100.0, 80]", "[100, \"a\", 80]"), "workspace_mm", "element 1");
  expect_device_error(replace(g, "grip_weight_n = 0.5", "grip_weight_n = 9"), "grip_weight_n");
  expect_device_error(replace(g, "grip_weight_n = 0.5", "grip_weight_n = 0.5\ncolour = 1"), "colour", "unknown key");
}

TEST(CoreProfile, FilesAndNames) {
  EXPECT_THROW(machine_profile_by_name("no-such-machine"), ProfileError);
  EXPECT_THROW(machine_profile_by_name("../machines/sherline-2001"), ProfileError);
  try {
    load_machine_profile("/nonexistent/x.toml");
    FAIL();
  } catch (const ProfileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.toml"), std::string::npos);
  }
}

TEST(CoreProfile, ConfigDirFollowsEnvironment) {
  const std::filesystem::path shipped = config_dir();
  EXPECT_TRUE(std::filesystem::exists(shipped / "machines" / "sherline-2001.toml"));
  const auto dir = std::filesystem::temp_directory_path() / "telemill_profile_test";
  std::filesystem::create_directories(dir / "machines");
  { std::ofstream(dir / "machines" / "tiny.toml") << kGoodMachine; }
  ASSERT_EQ(setenv("TELEMILL_CONFIG_DIR", dir.c_str(), 1), 0);
  EXPECT_EQ(config_dir(), dir);
  EXPECT_EQ(machine_profile_by_name("tiny").name, "m");
  EXPECT_THROW(machine_profile_by_name("sherline-2001"), ProfileError);
  unsetenv("TELEMILL_CONFIG_DIR");
  EXPECT_EQ(config_dir(), shipped);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace telemill
