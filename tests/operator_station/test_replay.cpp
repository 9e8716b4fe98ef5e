// The replay backend and its file parser: good files play back exactly;
// every kind of bad file is refused with the file name and line.

#include <gtest/gtest.h>

#include <fstream>

#include "run_setup.hpp"
#include "telemill/operator_station/replay.hpp"

namespace telemill {
namespace {

std::string parse_error(const std::string& text) {
  try {
    parse_replay(text, "traj.csv");
  } catch (const ReplayError& e) {
    return e.what();
  }
  return "";
}

TEST(ReplayParser, AcceptsColumnsInAnyOrderWithExtras) {
  const auto pts = parse_replay(
      "# comment\nextra,p_H_z_mm,t_s,p_H_x_mm,p_H_y_mm\n"
      "9,3,0.0,1,2\n"
      "9,6,0.5,4,5\r\n"
      "\n"
      "9,9,1.0,7,8",
      "x");
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_DOUBLE_EQ(pts[1].t_s, 0.5);
  EXPECT_DOUBLE_EQ(pts[1].p_H.x(), 4.0);
  EXPECT_DOUBLE_EQ(pts[1].p_H.y(), 5.0);
  EXPECT_DOUBLE_EQ(pts[2].p_H.z(), 9.0);
}

TEST(ReplayParser, BadFilesNameFileAndLine) {
  const std::string head = "t_s,p_H_x_mm,p_H_y_mm,p_H_z_mm\n";
  EXPECT_EQ(parse_error(""), "traj.csv:1: empty file: no header row");
  EXPECT_NE(parse_error("t_s,x,y,z\n0,1,2,3\n").find("traj.csv:1: header has no column 'p_H_x_mm'"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n0.1,1,2\n").find("traj.csv:3: expected 4 fields"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n0.1,1,abc,3\n").find("traj.csv:3: column p_H_y_mm: 'abc'"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n0.1,nan,2,3\n").find("traj.csv:3: column p_H_x_mm"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n0.1,1e999,2,3\n").find("traj.csv:3"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n0.2,1,2,3\n0.2,1,2,3\n").find("traj.csv:4: time 0.2"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n").find("need at least two samples"), std::string::npos);
  EXPECT_NE(parse_error("t_s,t_s,p_H_x_mm,p_H_y_mm,p_H_z_mm\n").find("twice"), std::string::npos);
  EXPECT_NE(parse_error(head + "0,1,2,3\n0.1,1,2,3 4\n").find("traj.csv:3"), std::string::npos);
}

TEST(ReplayDevice, PlaysTheRecordingBack) {
  SimClock clock;
  ReplayDevice d(clock, 5.0, {{1.0, HapticPoint(0, 0, 0)}, {2.0, HapticPoint(10, 0, 0)}}, "mem");
  DeviceSample s;
  ASSERT_EQ(d.read(MonoTime{0}, s), Status::ok);  // playback starts at the first read
  EXPECT_DOUBLE_EQ(s.p_H.x(), 0.0);
  clock.set(MonoTime{500'000'000});
  ASSERT_EQ(d.read(clock.now(), s), Status::ok);
  EXPECT_DOUBLE_EQ(s.p_H.x(), 5.0);
  EXPECT_DOUBLE_EQ(s.v_H.x(), 10.0);
}

// A corrupt replay file stops set-up with file and line; nothing runs.
TEST(ReplayBackend, CorruptFileIsRefusedAtSetUp) {
  const std::string file = std::string(TELEMILL_OS_TEST_TMP) + "/corrupt_replay.csv";
  std::ofstream(file) << "t_s,p_H_x_mm,p_H_y_mm,p_H_z_mm\n0,0,0,0\n0.001,0,0,\n";
  RunSpec spec;
  spec.backend = "replay";
  spec.replay_file = file;
  try {
    make_run(spec);
    FAIL() << "corrupt file accepted";
  } catch (const ReplayError& e) {
    EXPECT_NE(std::string(e.what()).find(file + ":3: column p_H_z_mm"), std::string::npos) << e.what();
  }
  spec.replay_file = file + ".missing";
  EXPECT_THROW(make_run(spec), ReplayError);
}

// A run's own recording replays: the replayed grip follows it exactly.
TEST(ReplayBackend, ReplaysARecordedRun) {
  const std::string dir = std::string(TELEMILL_OS_TEST_TMP) + "/replay_source";
  RunSpec spec;
  spec.task = "plane-scan";
  spec.record_dir = dir;
  spec.duration_s = 3.0;
  auto src = make_run(spec);
  src->run();
  const auto knots = load_replay(dir + "/haptic.csv");
  ASSERT_EQ(knots.size(), src->app->recorder()->haptic_rows());

  RunSpec rs;
  rs.task = "plane-scan";
  rs.backend = "replay";
  rs.replay_file = dir + "/haptic.csv";
  auto rep = make_run(rs);
  rep->app->step_to(MonoTime{2'000'000'000});
  const GripSnapshot g = rep->app->grip_snapshot();
  HapticPoint p;
  HapticVec v;
  HandTrajectory(knots).sample(2.0, p, v);
  EXPECT_NEAR(g.p_H[0], p.x(), 1e-9);
  EXPECT_NEAR(g.p_H[2], p.z(), 1e-9);
}

}  // namespace
}  // namespace telemill
