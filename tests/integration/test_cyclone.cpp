// A participant of another DDS vendor while the demo runs (a real
// machine_site and operator_station over real DDS): telemill_cyclone_peer,
// on Eclipse Cyclone DDS 0.10, joins the machine's partition once the machine
// is RUNNING and for 6 s reads what it can and writes setpoints (a foreign
// session, the live one far ahead), enable / home elsewhere / e-stop
// commands and the station's heartbeat.
// Secured (the demo's default) it reads nothing and the run is as if it had
// never been there; against --insecure it reads the status and its e-stop is
// obeyed, so the secured checks can fail. Domains 82-83.

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <future>
#include <string>
#include <thread>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

struct Intrusion {
  DemoRun demo;
  bool saw_running{false};
  int peer_exit{-1};
  nlohmann::json report;  // the Cyclone peer's
};

std::string explain(const Intrusion& r) {
  return "demo exit " + std::to_string(r.demo.exit_code) + "\nsummary: " + r.demo.summary.dump(2) +
         "\ncyclone peer exit " + std::to_string(r.peer_exit) + ": " + r.report.dump() + "\nlauncher output:\n" +
         tail_of(r.demo.out_dir.string() + ".stdout") + "\nmachine log:\n" +
         tail_of(r.demo.out_dir / "machine_site.log");
}

bool log_has(const std::filesystem::path& p, const std::string& text) {
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(text) != std::string::npos) return true;
  }
  return false;
}

// The demo (14 s of operator run) and, once its machine logs RUNNING, the
// Cyclone peer on its domain for 6 s.
Intrusion run_with_cyclone(const std::string& name, int domain_id, bool insecure) {
  const std::string domain = std::to_string(domain_id);
  std::vector<std::string> args{"--duration", "14s", "--delay", "100ms", "--domain", domain};
  if (insecure) args.push_back("--insecure");
  auto demo = std::async(std::launch::async, [&] { return run_demo(name, args); });
  Intrusion r;
  // run_demo's output directory, where the machine site logs its states.
  const auto log = std::filesystem::temp_directory_path() / ("telemill-it-" + std::to_string(::getpid()) + "-" + name) /
                   "machine_site.log";
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!r.saw_running && std::chrono::steady_clock::now() < until &&
         demo.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    r.saw_running = log_has(log, "state RUNNING");
  }
  if (r.saw_running) {
    const auto report = std::filesystem::temp_directory_path() /
                        ("telemill-it-" + std::to_string(::getpid()) + "-" + name + ".cyclone");
    const std::string cmd = (bin_dir() / "telemill_cyclone_peer").string() + " --domain " + domain +
                            " --machine-id 1 --after 1 --duration 6 > " + report.string() + " 2>&1";
    const int rc = std::system(cmd.c_str());
    r.peer_exit = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    std::ifstream in(report);
    std::string line, last;
    while (std::getline(in, line)) {
      if (!line.empty() && line.front() == '{') last = line;
    }
    r.report = nlohmann::json::parse(last, nullptr, /*allow_exceptions=*/false);
    std::printf("[ measured ] %s: %s\n", name.c_str(), last.c_str());
  }
  r.demo = demo.get();
  return r;
}

std::uint64_t u(const nlohmann::json& j, const char* key) {
  return j.value(key, std::uint64_t{0});
}

TEST(CycloneIntruder, ReadsNothingAndTheSecuredRunGoesOnAsIfItWereNotThere) {
  const Intrusion r = run_with_cyclone("cyclone_secured", 82, false);
  ASSERT_TRUE(r.saw_running) << explain(r);
  ASSERT_EQ(r.peer_exit, 0) << explain(r);
  ASSERT_TRUE(r.report.is_object()) << explain(r);
  ASSERT_TRUE(r.demo.summary.is_object()) << explain(r);
  const auto& a = r.report;
  // On the network and writing all along (else the rest proves nothing)...
  EXPECT_GE(u(a, "participants_seen"), 2u) << "it never saw the demo's participants: " << explain(r);
  EXPECT_GT(u(a, "written"), 1000u) << explain(r);
  EXPECT_GT(u(a, "commands_sent"), 30u) << explain(r);
  // ...and nothing matched, nothing read.
  EXPECT_EQ(u(a, "writer_matches"), 0u) << explain(r);
  EXPECT_EQ(u(a, "reader_matches"), 0u) << explain(r);
  EXPECT_EQ(u(a, "read_status"), 0u) << explain(r);
  EXPECT_EQ(u(a, "read_heartbeats"), 0u) << explain(r);
  EXPECT_EQ(u(a, "acks"), 0u) << explain(r);

  // Nothing of it reached the machine: not even a refusal; no hold but the
  // stream's end; every setpoint the station sent received and executed.
  const auto& s = r.demo.summary;
  EXPECT_EQ(s["machine"]["rejected"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["machine"]["holds"].get<std::uint64_t>(), 1u) << "a hold besides the stream's end: " << explain(r);
  EXPECT_EQ(s["machine"]["state"], "HOLD") << explain(r);
  EXPECT_EQ(s["machine"]["stencil_violations"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["machine"]["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_executed"], s["link"]["setpoints_sent"]) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_received"], s["link"]["setpoints_sent"]) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_missing"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["link"]["samples_far_ahead"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["link"]["samples_invalid"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_TRUE(s["ok"].get<bool>()) << explain(r);
  EXPECT_EQ(r.demo.exit_code, 0) << explain(r);
}

// The control: the same against an --insecure demo. The Cyclone peer reads
// the status (the vendors agree on type names and XCDR1), the machine refuses
// its setpoints and commands by writer, and obeys its e-stop: on an open
// domain anyone can stop the mill, which is what the security is for.
TEST(CycloneIntruder, ReadsTheStatusOfAnInsecureRunAndItsEStopIsObeyed) {
  const Intrusion r = run_with_cyclone("cyclone_insecure", 83, true);
  ASSERT_TRUE(r.saw_running) << explain(r);
  ASSERT_EQ(r.peer_exit, 0) << explain(r);
  ASSERT_TRUE(r.report.is_object()) << explain(r);
  ASSERT_TRUE(r.demo.summary.is_object()) << explain(r);
  const auto& a = r.report;
  EXPECT_EQ(u(a, "writer_matches"), 3u) << explain(r);
  EXPECT_EQ(u(a, "reader_matches"), 3u) << explain(r);
  EXPECT_GT(u(a, "read_status"), 0u) << "Cyclone could not read Fast DDS's status: " << explain(r);
  ASSERT_TRUE(a.contains("last_status")) << explain(r);
  EXPECT_EQ(a["last_status"]["machine_id"], 1) << explain(r);
  EXPECT_EQ(a["live_session_written"], a["last_status"]["session_id"])
      << "it did not take the live session from the status it read: " << explain(r);
  EXPECT_GT(u(a, "estops_accepted"), 0u) << explain(r);

  const auto& s = r.demo.summary;
  EXPECT_EQ(s["machine"]["state"], "ESTOP") << explain(r);
  const auto& by = s["machine"]["rejected_by_reason"];
  EXPECT_GE(by.value("from a writer that does not own the session", std::uint64_t{0}), 1u) << explain(r);
  EXPECT_EQ(s["machine"]["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_FALSE(s["ok"].get<bool>()) << explain(r);
}

}  // namespace
}  // namespace telemill::testing
