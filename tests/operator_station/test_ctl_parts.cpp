// telemill-ctl's parsing and printing, without DDS: every bad input is
// refused naming the text, and a refusal names the machine's owner and how
// to take over.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "args.hpp"
#include "print.hpp"

namespace telemill::ctl {
namespace {

template <typename F>
std::string usage_error(F&& f) {
  try {
    f();
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CtlArgs, CommandsMapToTheMachinesCommands) {
  EXPECT_EQ(parse_command("enable"), CommandType::enable);
  EXPECT_EQ(parse_command("home"), CommandType::home);
  EXPECT_EQ(parse_command("hold"), CommandType::feed_hold);
  EXPECT_EQ(parse_command("resume"), CommandType::resume);
  EXPECT_EQ(parse_command("estop"), CommandType::estop);
  EXPECT_EQ(parse_command("reset"), CommandType::reset);
  EXPECT_EQ(command_names().size(), 6u);
  EXPECT_NE(usage_error([] { parse_command("Enable"); }).find("unknown command 'Enable'"), std::string::npos);
  EXPECT_NE(usage_error([] { parse_command("disable"); }).find("expected one of enable, home"), std::string::npos);
}

TEST(CtlArgs, MachineIdsAreWholePositiveNumbers) {
  EXPECT_EQ(parse_machine_id("1"), 1u);
  EXPECT_EQ(parse_machine_id("4294967295"), 4294967295u);
  for (const char* bad : {"", "0", "-1", "1.5", "m1", "4294967296", " 1", "1 "}) {
    EXPECT_NE(usage_error([&] { parse_machine_id(bad); }).find("machine id '" + std::string(bad) + "'"),
              std::string::npos)
        << bad;
  }
}

TEST(CtlArgs, PointsAreThreeFiniteNumbers) {
  EXPECT_EQ(parse_point_mm("40,20.5,-1e-3", "--at"), MachinePoint(40.0, 20.5, -1e-3));
  for (const char* bad : {"", "1,2", "1,2,3,4", "1,,3", "a,2,3", "1,2,nan", "1,2,inf", "1;2;3"}) {
    EXPECT_NE(usage_error([&] { parse_point_mm(bad, "--at"); }).find("--at '" + std::string(bad) + "'"),
              std::string::npos)
        << bad;
  }
}

TEST(CtlArgs, HomeNeedsAPositionAndNothingElseTakesOne) {
  const SendRequest h = make_send_request("3", "home", "10,5,5", "2s");
  EXPECT_EQ(h.machine_id, 3u);
  EXPECT_EQ(h.type, CommandType::home);
  EXPECT_EQ(h.home_p_M, MachinePoint(10, 5, 5));
  EXPECT_EQ(h.timeout, std::chrono::seconds(2));
  EXPECT_NE(usage_error([] { make_send_request("1", "home", "", "10s"); }).find("home needs the position"),
            std::string::npos);
  EXPECT_NE(usage_error([] { make_send_request("1", "hold", "1,2,3", "10s"); }).find("--at is for home only"),
            std::string::npos);
  EXPECT_NE(usage_error([] { make_send_request("1", "hold", "", "soon"); }).find("--timeout"), std::string::npos);
  EXPECT_NE(usage_error([] { make_send_request("1", "hold", "", "0s"); }).find("longer than zero"), std::string::npos);
}

TEST(CtlPrint, OwnerIsFreeThisToolOrTheControllersId) {
  EXPECT_EQ(owner_text(0, 42), "free");
  EXPECT_EQ(owner_text(42, 42), "this tool");
  EXPECT_EQ(owner_text(0xbcd15d88faa47cc9ull, 42), "0xbcd15d88faa47cc9");
}

TEST(CtlPrint, ARefusalNamesTheReasonTheOwnerAndHowToTakeOver) {
  SendRequest r = make_send_request("1", "resume", "", "10s");
  SendOutcome o;
  o.kind = SendOutcome::Kind::refused;
  o.ack.accepted = false;
  o.ack.reason = Reason::foreign_writer;
  o.ack.state_after = MachineState::running;
  o.ack_round_trip_ms = 2.5;
  MachineStatus s;
  s.state = MachineState::running;
  s.controller_id = 0x1234;
  o.after = s;
  o.own_controller_id = 99;
  const std::string t = outcome_text(o, r, 7);
  EXPECT_NE(t.find("machine 1: resume REFUSED: from a writer that does not own the session; state RUNNING"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("controlled by participant 0x0000000000001234"), std::string::npos) << t;
  EXPECT_NE(t.find("operator_station --take-control"), std::string::npos) << t;
  EXPECT_EQ(outcome_exit_code(o), 1);
  // Another reason says only the reason.
  o.ack.reason = Reason::wrong_state;
  const std::string w = outcome_text(o, r, 7);
  EXPECT_NE(w.find("REFUSED: wrong state for command; state RUNNING"), std::string::npos) << w;
  EXPECT_EQ(w.find("take-control"), std::string::npos) << w;
}

TEST(CtlPrint, ExitCodesFollowTheOutcome) {
  SendOutcome o;
  o.kind = SendOutcome::Kind::accepted;
  EXPECT_EQ(outcome_exit_code(o), 0);
  o.kind = SendOutcome::Kind::no_machine;
  EXPECT_EQ(outcome_exit_code(o), 3);
  o.kind = SendOutcome::Kind::no_ack;
  EXPECT_EQ(outcome_exit_code(o), 3);
  const SendRequest r = make_send_request("5", "estop", "", "1s");
  o.kind = SendOutcome::Kind::no_machine;
  o.waited_s = 1.0;
  EXPECT_NE(outcome_text(o, r, 9).find("no machine site 5 answered on DDS domain 9 within 1.0 s"), std::string::npos);
}

TEST(CtlPrint, TheListingSaysWhatItsLatencyIs) {
  Listing l;
  l.partitions = {"telemill/m1"};
  l.listed_at_ns = 2'000'000'000;
  link::FleetMachine m;
  m.status.machine_id = 1;
  m.status.state = MachineState::ready;
  m.status.link_round_trip_ms = 1.25;
  m.received_ns = 1'990'000'000;
  l.machines.push_back(m);
  const std::string t = listing_table(l, "HEADER");
  EXPECT_EQ(t.rfind("HEADER\n", 0), 0u) << t;
  EXPECT_NE(t.find("READY"), std::string::npos) << t;
  EXPECT_NE(t.find("1.25"), std::string::npos) << t;
  EXPECT_NE(t.find("RTT: the machine's heartbeat round trip to its stations"), std::string::npos) << t;
  const std::string j = listing_json(l, 7, "INSECURE");
  EXPECT_NE(j.find("\"age_ms\": 10.0"), std::string::npos) << j;
  EXPECT_NE(j.find("\"rtt_ms\": 1.25"), std::string::npos) << j;
  EXPECT_NE(j.find("\"owner\": \"free\""), std::string::npos) << j;
}

}  // namespace
}  // namespace telemill::ctl
