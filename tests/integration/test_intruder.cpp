// Stray samples over real DDS between processes: while the demo runs (a real
// machine_site and operator_station), a stranger (telemill_link_intruder, a
// plain Fast DDS participant) writes well-formed samples of the project's
// own types into the machine's partition. The machine refuses them by who
// wrote them, without holding, and the live stream runs as if they had
// never come; an e-stop from anyone is obeyed.

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <future>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

constexpr const char* kForeign = "from a writer that does not own the session";

struct Intrusion {
  DemoRun demo;
  int intruder_exit{-1};
  nlohmann::json report;
};

std::string explain(const Intrusion& r) {
  return "demo exit " + std::to_string(r.demo.exit_code) + "\nsummary: " + r.demo.summary.dump(2) + "\nintruder exit " +
         std::to_string(r.intruder_exit) + ": " + r.report.dump(2) + "\nlauncher output:\n" +
         tail_of(r.demo.out_dir.string() + ".stdout") + "\nmachine log:\n" +
         tail_of(r.demo.out_dir / "machine_site.log");
}

// The demo and, at the same time, the intruder on its domain: the intruder
// waits until the machine is RUNNING, then 3 s more, then attacks.
Intrusion run_with_intruder(const std::string& name, const std::string& attack, int salt) {
  const std::string domain = std::to_string(fresh_domain(salt));
  const std::filesystem::path report =
      std::filesystem::temp_directory_path() / ("telemill-it-" + std::to_string(::getpid()) + "-" + name + ".intruder");
  auto intruder = std::async(std::launch::async, [&] {
    const std::string cmd = (bin_dir() / "telemill_link_intruder").string() + " --domain " + domain + " --attack " +
                            attack + " --after 3 --wait 40 > " + report.string() + " 2>&1";
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  });
  Intrusion r;
  // Without DDS Security: these are the checks that stay in force inside an
  // authenticated domain (a stray or replayed sample of a permitted writer).
  r.demo = run_demo(name, {"--duration", "14s", "--delay", "100ms", "--domain", domain, "--insecure"});
  r.intruder_exit = intruder.get();
  std::ifstream in(report);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty() && line.front() == '{') last = line;
  }
  r.report = nlohmann::json::parse(last, nullptr, /*allow_exceptions=*/false);
  return r;
}

std::uint64_t rejected(const nlohmann::json& s, const char* reason) {
  const auto& r = s["machine"]["rejected_by_reason"];
  return r.contains(reason) ? r[reason].get<std::uint64_t>() : 0;
}

// What both sample attacks must leave: one refusal by writer, no hold but
// the stream's end, every setpoint the station sent executed, an OK run.
void expect_untouched_stream(const Intrusion& r) {
  const auto& s = r.demo.summary;
  EXPECT_EQ(rejected(s, kForeign), 1u) << explain(r);
  EXPECT_EQ(s["machine"]["rejected"].get<std::uint64_t>(), 1u) << explain(r);
  EXPECT_EQ(s["machine"]["holds"].get<std::uint64_t>(), 1u) << "a hold besides the stream's end: " << explain(r);
  EXPECT_EQ(s["link"]["setpoints_executed"], s["link"]["setpoints_sent"]) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_received"], s["link"]["setpoints_sent"])
      << "a stranger's sample counted as received: " << explain(r);
  EXPECT_EQ(s["link"]["setpoints_missing"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["link"]["samples_far_ahead"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_TRUE(s["ok"].get<bool>()) << explain(r);
  EXPECT_EQ(r.demo.exit_code, 0) << explain(r);
}

TEST(Intruder, ABatchWithAForeignSessionIsRefusedAndTheStreamRunsOn) {
  const Intrusion r = run_with_intruder("intruder_session", "foreign-session", 401);
  ASSERT_TRUE(r.demo.summary.is_object()) << explain(r);
  ASSERT_EQ(r.intruder_exit, 0) << explain(r);
  EXPECT_EQ(r.report["live"]["state"], "RUNNING") << explain(r);
  EXPECT_NE(r.report["written"]["session_id"], r.report["live"]["session_id"]) << explain(r);
  expect_untouched_stream(r);
}

// The live session 1000 sequence numbers ahead, from another writer: it has
// a filter slot of its own, so it is no gap in the live stream and does not
// make the live stream's next points look like duplicates.
TEST(Intruder, ABatchOfTheLiveSessionFarAheadIsRefusedAndLosesNothing) {
  const Intrusion r = run_with_intruder("intruder_ahead", "ahead", 402);
  ASSERT_TRUE(r.demo.summary.is_object()) << explain(r);
  ASSERT_EQ(r.intruder_exit, 0) << explain(r);
  EXPECT_EQ(r.report["written"]["session_id"], r.report["live"]["session_id"]) << explain(r);
  EXPECT_EQ(r.report["written"]["sequence"].get<std::uint64_t>(),
            r.report["live"]["last_sequence"].get<std::uint64_t>() + 1000u)
      << explain(r);
  expect_untouched_stream(r);
}

// Commands from a stranger are refused while the station controls the
// machine, and the stream runs on; its e-stop is obeyed (e-stops are
// chained, as a plant's buttons are).
TEST(Intruder, AStrangersCommandsAreRefusedButItsEStopIsObeyed) {
  const Intrusion r = run_with_intruder("intruder_commands", "commands", 403);
  ASSERT_TRUE(r.demo.summary.is_object()) << explain(r);
  ASSERT_EQ(r.intruder_exit, 0) << explain(r);
  ASSERT_TRUE(r.report["commands"].is_array()) << explain(r);
  ASSERT_EQ(r.report["commands"].size(), 5u) << explain(r);
  for (const auto& c : r.report["commands"]) {
    SCOPED_TRACE(c.dump());
    EXPECT_TRUE(c["acked"].get<bool>()) << explain(r);
    EXPECT_FALSE(c.value("accepted", true));
    EXPECT_EQ(c.value("reason", ""), kForeign);
    EXPECT_EQ(c.value("state_after", ""), "RUNNING");
  }
  EXPECT_EQ(r.report["state_after_commands"], "RUNNING") << explain(r);
  EXPECT_TRUE(r.report["estop"].value("accepted", false)) << explain(r);
  EXPECT_EQ(r.report["state_after_estop"], "ESTOP") << explain(r);

  const auto& s = r.demo.summary;
  EXPECT_GE(rejected(s, kForeign), 5u) << explain(r);
  EXPECT_EQ(s["machine"]["state"], "ESTOP") << explain(r);
  EXPECT_EQ(s["machine"]["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  // The run did not do what the station asked, and says so.
  EXPECT_FALSE(s["ok"].get<bool>()) << explain(r);
}

}  // namespace
}  // namespace telemill::testing
