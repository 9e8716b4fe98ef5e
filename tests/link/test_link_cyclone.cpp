// A participant of another DDS vendor against a running machine_site: Eclipse
// Cyclone DDS 0.10 (telemill_cyclone_peer, the project's IDL compiled by
// Cyclone's idlc) on the machine's partition while a station streams. It
// reads the status, acks and heartbeat, and writes setpoints of a foreign
// session and of the live session far ahead, enable / home elsewhere /
// e-stop commands and the station's heartbeat.
// Secured, it reads nothing and changes nothing; the same program against an
// --insecure machine site reads the status and is obeyed (its e-stop stops
// the machine): the two vendors interoperate, so the secured result is the
// security's doing. Domains 80-81.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "secured_scenario.hpp"

using namespace std::chrono_literals;
using telemill::link::test::Child;
using telemill::link::test::MachineAndStation;
using telemill::link::test::pki;
using telemill::link::test::read_all;
namespace fs = std::filesystem;

namespace {

fs::path scratch() {
  static const fs::path p = fs::temp_directory_path() / ("telemill-cyclone-" + std::to_string(::getpid()));
  return p;
}

class CycloneAttack : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(scratch());
    const std::string d = dir();
    ASSERT_EQ(pki("init " + d), 0);
    ASSERT_EQ(pki("add " + d + " --role machine --name mach-m1 --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name st-m1 --machines 1"), 0);
  }
  static void TearDownTestSuite() { fs::remove_all(scratch()); }
  static std::string dir() { return (scratch() / "pki").string(); }
};

struct Attempt {
  nlohmann::json attacker;  // the Cyclone peer's report
  std::string station;      // the station's "STATION ..." line
  nlohmann::json machine;   // the machine site's summary
};

std::string explain(const Attempt& r) {
  return "cyclone: " + r.attacker.dump() + "\nstation: " + r.station + "\nmachine: " + r.machine.dump(2);
}

// One machine_site and one station streaming session 1 (6000 setpoints at
// 1 kHz), and the Cyclone peer for 5 s once the station has met the machine.
Attempt attempt(const std::string& name, int domain_id, const std::vector<std::string>& creds_machine,
                const std::vector<std::string>& creds_station) {
  Attempt r;
  const std::string domain = std::to_string(domain_id);
  MachineAndStation pair(scratch() / (name + "_machine.json"), domain, creds_machine, creds_station);
  if (!pair.streaming()) return r;
  Child cyclone(
      {TELEMILL_CYCLONE_PEER, "--domain", domain, "--machine-id", "1", "--live-session", "1", "--duration", "5"});
  const std::string report = cyclone.wait_line("{", 40s);
  r.attacker = nlohmann::json::parse(report, nullptr, /*allow_exceptions=*/false);
  r.station = pair.finish();
  r.machine = pair.machine_summary();
  std::printf("[ measured ] %s: %s\n[ measured ] %s\n", name.c_str(), report.c_str(), r.station.c_str());
  return r;
}

std::uint64_t u(const nlohmann::json& j, const char* key) {
  return j.value(key, std::uint64_t{0});
}

TEST_F(CycloneAttack, ReadsNothingAndChangesNothingOnASecuredMachineSite) {
  const Attempt r = attempt("secured", 80, {"--security", dir(), "--identity", "mach-m1"},
                            {"--security", dir(), "--identity", "st-m1"});
  ASSERT_TRUE(r.attacker.is_object()) << "the Cyclone peer reported nothing (or the station never met the machine)";
  ASSERT_FALSE(r.station.empty()) << "the legitimate station did not finish";
  ASSERT_TRUE(r.machine.is_object()) << "no machine summary";
  const auto& a = r.attacker;

  // It was on the network and did its part: it saw the secured participants'
  // announcements and wrote all along. Without these the rest proves nothing.
  EXPECT_TRUE(a.value("participant", false)) << explain(r);
  EXPECT_EQ(a.value("writers", 0), 3) << explain(r);
  EXPECT_EQ(a.value("readers", 0), 3) << explain(r);
  EXPECT_GE(u(a, "participants_seen"), 2u) << "it never saw the machine or the station: " << explain(r);
  EXPECT_GT(u(a, "written"), 1000u) << explain(r);
  EXPECT_GT(u(a, "commands_sent"), 30u) << explain(r);

  // What it got: no endpoint matched, nothing read.
  EXPECT_EQ(u(a, "writer_matches"), 0u) << explain(r);
  EXPECT_EQ(u(a, "reader_matches"), 0u) << explain(r);
  EXPECT_EQ(u(a, "read_status"), 0u) << explain(r);
  EXPECT_EQ(u(a, "read_heartbeats"), 0u) << explain(r);
  EXPECT_EQ(u(a, "acks"), 0u) << explain(r);

  // The live secured stream went on: every setpoint and the command reached the machine.
  unsigned long long sent = 0, acks = 0, machine_received = 0;
  ASSERT_EQ(std::sscanf(r.station.c_str(), "STATION sent=%llu acks=%llu machine_received=%llu", &sent, &acks,
                        &machine_received),
            3);
  EXPECT_GT(sent, 3000u);
  EXPECT_EQ(acks, 1u) << "the station's own command was not acknowledged";

  // The machine: never enabled (so it never moved), no e-stop, nothing of
  // the Cyclone peer's arrived.
  const nlohmann::json& m = r.machine;
  EXPECT_EQ(m["state"], "DISABLED") << explain(r);
  EXPECT_EQ(m["counters"]["steps_commanded"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(m["counters"]["executed"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(m["counters"]["holds"].get<std::uint64_t>(), 0u);
  const auto& l = m["link"];
  EXPECT_EQ(l["commands_received"].get<std::uint64_t>(), 1u) << "a command other than the station's arrived";
  // Every setpoint the machine saw is one of the station's 6000, delivered
  // or a gap between delivered ones; the Cyclone peer's 16 new setpoints per
  // 10 ms, of two sessions, would add thousands.
  const std::uint64_t seen = l["setpoints_delivered"].get<std::uint64_t>() + l["missing"].get<std::uint64_t>();
  EXPECT_LE(seen, 6000u) << "setpoints other than the station's arrived";
  EXPECT_GE(seen, 5400u) << "the station's stream did not go on";
  EXPECT_EQ(l["samples_far_ahead"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(l["peer_restarts"].get<std::uint64_t>(), 0u) << "a forged station heartbeat was taken for the station";
  EXPECT_EQ(l["samples_invalid"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(l["samples_wrong_machine"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(l["payloads_refused"].get<std::uint64_t>(), 0u);
}

// The control: the same program against an --insecure machine site. Both
// vendors agree on the type names and the encoding (XCDR1), so it reads the
// status and the acks, and the machine obeys it: an e-stop from anyone on an
// open domain is obeyed, which is what the security is for.
TEST_F(CycloneAttack, InteroperatesWithAnInsecureMachineSiteWhichObeysIt) {
  const Attempt r = attempt("insecure", 81, {"--insecure"}, {"--insecure"});
  ASSERT_TRUE(r.attacker.is_object()) << "the Cyclone peer reported nothing (or the station never met the machine)";
  ASSERT_TRUE(r.machine.is_object()) << "no machine summary";
  const auto& a = r.attacker;
  EXPECT_EQ(u(a, "writer_matches"), 3u) << explain(r);
  EXPECT_EQ(u(a, "reader_matches"), 3u) << explain(r);
  EXPECT_GT(u(a, "read_status"), 0u) << "Cyclone could not read Fast DDS's status: " << explain(r);
  EXPECT_GT(u(a, "read_heartbeats"), 0u) << explain(r);
  ASSERT_TRUE(a.contains("last_status")) << explain(r);
  EXPECT_EQ(a["last_status"]["machine_id"], 1) << "the status decoded to garbage: " << explain(r);
  EXPECT_EQ(a["last_status"]["estop"], true) << "the last status read is not ESTOP: " << explain(r);
  EXPECT_GT(u(a, "acks"), 0u) << explain(r);
  EXPECT_GT(u(a, "estops_accepted"), 0u) << explain(r);

  const nlohmann::json& m = r.machine;
  EXPECT_EQ(m["state"], "ESTOP") << explain(r);
  const auto& l = m["link"];
  EXPECT_GT(l["commands_received"].get<std::uint64_t>(), 1u) << explain(r);
  EXPECT_GT(l["setpoints_delivered"].get<std::uint64_t>() + l["missing"].get<std::uint64_t>(), 6000u)
      << "Fast DDS could not read Cyclone's setpoints: " << explain(r);
  EXPECT_EQ(l["samples_invalid"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(l["payloads_refused"].get<std::uint64_t>(), 0u) << "Cyclone's encoding was refused: " << explain(r);
}

}  // namespace
