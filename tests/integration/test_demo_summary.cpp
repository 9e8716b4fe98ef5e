// The demo's verdict (docs/link.md, "The loopback demo and its summary"),
// fed with summaries and a recording written here: the executed share
// outside declared outages, holds recovered or explained, a restarted
// machine that was not re-homed, and counts that cannot wrap.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <string>

#include "summary.hpp"

namespace telemill::demo {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kT0 = 1000.0;  // the recording's first send, CLOCK_MONOTONIC seconds
constexpr double kPeriod = 1.0 / 30.0;

class Verdict : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("telemill-summary-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    station_ = {{"ok", true}, {"problems", ""}, {"analysis", {{"setpoints_sent", 600}}}};
    machine_ = {{"state", "HOLD"},
                {"reason", "setpoint missing at playout time"},
                {"counters", {{"received", 600}, {"executed", 600}, {"holds", 1}, {"steps_lost", 0}}}};
    in_.delay = std::chrono::milliseconds(100);
    in_.duration = std::chrono::seconds(20);
    in_.station_file = dir_ / "station.json";
    in_.machine_file = dir_ / "machine.json";
    in_.first_machine_file = in_.machine_file;
    in_.station_recording = dir_ / "analysis.csv";
  }
  void TearDown() override { fs::remove_all(dir_); }

  // n setpoints sent every period from kT0, as the station records them (an
  // analysis step that sent nothing has sequence 0).
  void write_recording(int n, const fs::path& file) {
    std::ofstream f(file);
    f << std::setprecision(17) << "t_s,flags,session,sequence,link_up\n";
    for (int k = 0; k < n; ++k) {
      f << kT0 + k * kPeriod << ",0,1," << k + 1 << ",1\n";
      f << kT0 + (k + 0.5) * kPeriod << ",0,1,0,1\n";
    }
  }
  Summary run() {
    std::ofstream(in_.station_file) << station_.dump();
    std::ofstream(in_.machine_file) << machine_.dump();
    return merge(in_);
  }
  static json parsed(const Summary& s) { return json::parse(s.json); }

  fs::path dir_;
  json station_, machine_;
  SummaryInputs in_;
};

TEST_F(Verdict, ACleanRunIsOk) {
  const Summary s = run();
  EXPECT_TRUE(s.ok) << s.human;
  const json j = parsed(s);
  EXPECT_EQ(j["link"]["setpoints_expected"].get<std::uint64_t>(), 600u);
  EXPECT_EQ(j["link"]["sent_in_outages"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["link"]["setpoints_lost"].get<std::uint64_t>(), 0u);
  EXPECT_TRUE(j["holds"]["drained_at_end"].get<bool>());
  EXPECT_EQ(j["holds"]["unexplained"].get<std::uint64_t>(), 0u);
}

TEST_F(Verdict, TheExecutedShareMustReachNinetyNinePercent) {
  machine_["counters"]["executed"] = 594;  // 99.0 %
  EXPECT_TRUE(run().ok);
  machine_["counters"]["executed"] = 593;
  const Summary s = run();
  EXPECT_FALSE(s.ok);
  EXPECT_NE(parsed(s)["problems"].get<std::string>().find("machine executed 593 of 600 setpoints"), std::string::npos)
      << s.human;
}

TEST_F(Verdict, ANothingExecutedRunFails) {
  machine_["counters"]["executed"] = 0;
  machine_["state"] = "DISABLED";
  machine_["reason"] = "none";
  machine_["counters"]["holds"] = 0;
  const Summary s = run();
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.human.find("machine executed 0 of 600"), std::string::npos) << s.human;
}

// Another machine's setpoints or commands at the station's link are wiring
// errors: carried into the summary apart, each failing the run.
TEST_F(Verdict, RefusalsAtTheStationAreCountedApartAndFail) {
  station_["dds"] = {{"setpoints_refused_local", 0}, {"commands_refused_local", 2}};
  Summary s = run();
  EXPECT_FALSE(s.ok);
  json j = parsed(s);
  EXPECT_EQ(j["link"]["commands_refused_at_station"].get<std::uint64_t>(), 2u);
  EXPECT_EQ(j["link"]["setpoints_refused_at_station"].get<std::uint64_t>(), 0u);
  EXPECT_NE(s.human.find("refused 2 commands for another machine"), std::string::npos) << s.human;
  EXPECT_EQ(s.human.find("setpoints for another machine"), std::string::npos) << s.human;
  station_["dds"] = {{"setpoints_refused_local", 3}, {"commands_refused_local", 0}};
  s = run();
  EXPECT_FALSE(s.ok);
  j = parsed(s);
  EXPECT_EQ(j["link"]["setpoints_refused_at_station"].get<std::uint64_t>(), 3u);
  EXPECT_EQ(j["link"]["commands_refused_at_station"].get<std::uint64_t>(), 0u);
  EXPECT_NE(s.human.find("refused 3 setpoints for another machine"), std::string::npos) << s.human;
}

// Setpoints sent into a declared stall are counted apart; the rest must be
// executed. The same run without the stall declared fails.
TEST_F(Verdict, SetpointsSentIntoADeclaredStallAreCountedApart) {
  write_recording(600, in_.station_recording);
  in_.stall_from_mono_s = kT0 + 8.0;
  in_.stall_to_mono_s = kT0 + 11.0;
  // Sent in [8 s - 100 ms, 11 s]: the window opens one delay early.
  std::uint64_t inside = 0;
  for (int k = 0; k < 600; ++k) {
    const double t = kT0 + k * kPeriod;
    if (t >= in_.stall_from_mono_s - 0.1 && t <= in_.stall_to_mono_s) ++inside;
  }
  ASSERT_GT(inside, 80u);
  machine_["counters"]["received"] = 600 - inside;
  machine_["counters"]["executed"] = 600 - inside;
  machine_["counters"]["holds"] = 2;  // the stall, then the end
  const Summary s = run();
  EXPECT_TRUE(s.ok) << s.human;
  const json j = parsed(s);
  EXPECT_EQ(j["link"]["sent_in_outages"].get<std::uint64_t>(), inside);
  EXPECT_EQ(j["link"]["setpoints_expected"].get<std::uint64_t>(), 600u - inside);
  EXPECT_EQ(j["link"]["setpoints_lost"].get<std::uint64_t>(), 0u);
  EXPECT_DOUBLE_EQ(j["link"]["executed_share"].get<double>(), 1.0);

  in_.stall_from_mono_s = in_.stall_to_mono_s = -1.0;
  const Summary undeclared = run();
  EXPECT_FALSE(undeclared.ok);
  EXPECT_NE(undeclared.human.find("neither recovered nor explained"), std::string::npos) << undeclared.human;
}

// The machine says when its link (and so its stall clock) opened: the window
// is then the sends that would arrive in the machine's stall.
TEST_F(Verdict, AStallIsPlacedWhereTheMachinesLinkOpened) {
  write_recording(600, in_.station_recording);
  in_.stall_at = std::chrono::seconds(5);
  in_.stall_for = std::chrono::seconds(3);
  in_.stall_from_mono_s = kT0 + 4.0;  // as scheduled by the launcher: not used
  in_.stall_to_mono_s = kT0 + 12.0;
  machine_["link"]["opened_mono_s"] = {kT0 + 0.5, kT0 + 0.6};
  std::uint64_t inside = 0;
  for (int k = 0; k < 600; ++k) {
    const double t = kT0 + k * kPeriod;
    if (t >= kT0 + 0.5 + 5.0 - 0.1 && t <= kT0 + 0.6 + 8.0 - 0.1) ++inside;
  }
  machine_["counters"]["executed"] = 600 - inside;
  machine_["counters"]["holds"] = 2;
  const Summary s = run();
  EXPECT_TRUE(s.ok) << s.human;
  EXPECT_EQ(parsed(s)["link"]["sent_in_outages"].get<std::uint64_t>(), inside);
  machine_["counters"]["executed"] = 600 - inside - 10;
  EXPECT_FALSE(run().ok) << "ten lost outside the machine's stall";
}

TEST_F(Verdict, ADeclaredStallWithoutARecordingCannotBeJudged) {
  in_.stall_from_mono_s = kT0 + 8.0;
  in_.stall_to_mono_s = kT0 + 11.0;
  const Summary s = run();
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.human.find("no readable recording"), std::string::npos) << s.human;
}

TEST_F(Verdict, ARestartedMachineThatExecutedNothingWasNotReHomed) {
  write_recording(240, in_.station_recording);  // 8 s of stream, then the kill
  in_.fault = "machine";
  in_.restarted = true;
  in_.kill_mono_s = kT0 + 8.0;
  in_.restart_mono_s = kT0 + 10.0;
  station_["analysis"]["setpoints_sent"] = 240;
  machine_ = {{"state", "DISABLED"},
              {"reason", "none"},
              {"counters", {{"received", 0}, {"executed", 0}, {"holds", 0}, {"steps_lost", 0}}}};
  const Summary s = run();
  EXPECT_FALSE(s.ok);
  const json j = parsed(s);
  EXPECT_NE(
      j["problems"].get<std::string>().find("machine restarted and was not re-homed (operator action: enable, home)"),
      std::string::npos)
      << s.human;
  // What the killed machine got cannot be checked, and nothing was sent after.
  EXPECT_EQ(j["link"]["setpoints_expected"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(
      j["link"]["sent_to_killed_machine"].get<std::uint64_t>() + j["link"]["sent_in_outages"].get<std::uint64_t>(),
      240u);

  // Re-homed: the restarted machine ran the station's new stream.
  write_recording(480, in_.station_recording);
  station_["analysis"]["setpoints_sent"] = 480;
  station_["analysis"]["recoveries"] = 1;
  machine_ = {{"state", "HOLD"},
              {"reason", "setpoint missing at playout time"},
              {"counters", {{"received", 200}, {"executed", 200}, {"holds", 1}, {"steps_lost", 0}}}};
  const Summary back = run();
  const json jb = parsed(back);
  // Sent after the restart: rows from 10 s to 16 s.
  std::uint64_t after = 0;
  for (int k = 0; k < 480; ++k) after += kT0 + k * kPeriod > in_.restart_mono_s ? 1 : 0;
  EXPECT_EQ(jb["link"]["setpoints_expected"].get<std::uint64_t>(), after);
  EXPECT_EQ(jb["problems"].get<std::string>().find("not re-homed"), std::string::npos) << back.human;
}

TEST_F(Verdict, HoldsMustBeRecoveredOrExplained) {
  machine_["counters"]["holds"] = 3;
  const Summary s = run();
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.human.find("2 machine hold(s) neither recovered nor explained"), std::string::npos) << s.human;
  station_["analysis"]["recoveries"] = 2;
  station_["analysis"]["holds_seen"] = 2;
  EXPECT_TRUE(run().ok);
  // The station waits for the operator: that explains the last hold only.
  station_["analysis"]["recoveries"] = 1;
  station_["analysis"]["awaiting_operator"] = "machine needs homing";
  const Summary waiting = run();
  EXPECT_TRUE(waiting.ok) << waiting.human;
  EXPECT_EQ(parsed(waiting)["holds"]["awaiting_operator"].get<std::string>(), "machine needs homing");
  station_["analysis"]["recoveries"] = 0;
  EXPECT_FALSE(run().ok);
}

TEST_F(Verdict, CountsCannotWrapOrGoNegative) {
  station_["analysis"]["setpoints_sent"] = -5;
  machine_["counters"]["received"] = 10;
  machine_["counters"]["executed"] = 10;
  const json j = parsed(run());
  EXPECT_EQ(j["link"]["setpoints_sent"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["link"]["setpoints_lost"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["link"]["setpoints_expected"].get<std::uint64_t>(), 0u);
}

TEST_F(Verdict, StepsLostAndViolationsFail) {
  machine_["counters"]["steps_lost"] = 4;
  EXPECT_FALSE(run().ok);
  machine_["counters"]["steps_lost"] = 0;
  machine_["monitor"] = {{"stencil_violations", 1}};
  const Summary s = run();
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.human.find("stencil_violations"), std::string::npos);
}

}  // namespace
}  // namespace telemill::demo
