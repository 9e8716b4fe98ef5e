// Fault tests with both halves as separate processes over real DDS: either
// process killed with SIGKILL mid-move and restarted; two machine sites on
// one domain at once.

#include <gtest/gtest.h>

#include <future>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

std::string explain(const DemoRun& r) {
  return "exit " + std::to_string(r.exit_code) + "\nsummary: " + r.summary.dump(2) + "\nlauncher output:\n" +
         tail_of(r.out_dir.string() + ".stdout");
}

std::uint64_t rejected(const nlohmann::json& machine, const char* reason) {
  const auto& r = machine["rejected_by_reason"];
  return r.contains(reason) ? r[reason].get<std::uint64_t>() : 0;
}

TEST(Faults, MachineSiteKilledMidMoveIsDetectedAndComesBackNeedingHome) {
  const DemoRun r = run_demo("kill_machine", {"--duration", "16s", "--delay", "100ms", "--kill", "machine@8s",
                                              "--restart-after", "2s", "--domain", std::to_string(fresh_domain(201))});
  ASSERT_TRUE(r.summary.is_object()) << explain(r);
  const auto& s = r.summary;
  // The station saw the machine go (and froze the virtual tool).
  EXPECT_GE(s["link"]["lost_events_at_station"].get<std::uint64_t>(), 1u) << explain(r);
  EXPECT_LE(s["link"]["station_detect_s"].get<double>(), 1.5) << "loss detected too late: " << explain(r);
  // The restarted machine knows it does not know where it is: it comes up
  // with its drives off and must be enabled and homed again; the station
  // does not anchor to an un-homed machine, so not one step is taken.
  const std::string state = s["machine"]["state"].get<std::string>();
  EXPECT_TRUE(state == "DISABLED" || state == "NEEDS_HOME") << explain(r);
  EXPECT_EQ(s["link"]["setpoints_executed"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["machine"]["steps_commanded"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["exit"]["operator_station"].get<int>(), 0) << explain(r);
  // A run whose restarted machine did nothing is not OK, and says why.
  EXPECT_FALSE(s["ok"].get<bool>()) << explain(r);
  EXPECT_NE(
      s["problems"].get<std::string>().find("machine restarted and was not re-homed (operator action: enable, home)"),
      std::string::npos)
      << explain(r);
  EXPECT_NE(r.exit_code, 0) << explain(r);
}

TEST(Faults, OperatorStationKilledMidMoveHoldsTheMachineAndResumesWithoutAJump) {
  const DemoRun r = run_demo("kill_operator", {"--duration", "20s", "--delay", "100ms", "--kill", "operator@8s",
                                               "--restart-after", "2s", "--domain", std::to_string(fresh_domain(202))});
  ASSERT_TRUE(r.summary.is_object()) << explain(r);
  const auto& m = r.summary["machine"];
  EXPECT_GE(r.summary["link"]["lost_events_at_machine"].get<std::uint64_t>(), 1u) << explain(r);
  EXPECT_LE(r.summary["link"]["machine_detect_s"].get<double>(), 1.5) << "loss detected too late: " << explain(r);
  EXPECT_GE(m["holds"].get<std::uint64_t>(), 1u) << explain(r);
  EXPECT_EQ(rejected(m, "stream does not start at the machine position"), 0u) << explain(r);
  EXPECT_EQ(m["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(m["limit_violations"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(m["envelope_violations"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(m["stencil_violations"].get<std::uint64_t>(), 0u) << explain(r);
  // The restarted station anchored on the machine and drove it again.
  EXPECT_GT(r.summary["link"]["setpoints_executed"].get<std::uint64_t>(), 300u) << explain(r);
  EXPECT_EQ(r.summary["exit"]["machine_site"].get<int>(), 0) << explain(r);
}

TEST(Faults, TwoMachineSitesShareOneDomainWithoutCrosstalk) {
  const std::string domain = std::to_string(fresh_domain(203));
  auto a = std::async(std::launch::async, [&] {
    return run_demo("two_a", {"--duration", "12s", "--delay", "50ms", "--machine-id", "1", "--domain", domain});
  });
  auto b = std::async(std::launch::async, [&] {
    return run_demo(
        "two_b", {"--duration", "12s", "--delay", "50ms", "--machine-id", "2", "--task", "raster", "--domain", domain});
  });
  const DemoRun ra = a.get();
  const DemoRun rb = b.get();
  for (const DemoRun* r : {&ra, &rb}) {
    ASSERT_TRUE(r->summary.is_object()) << explain(*r);
    EXPECT_EQ(r->exit_code, 0) << explain(*r);
    EXPECT_EQ(r->summary["link"]["setpoints_lost"].get<std::uint64_t>(), 0u) << explain(*r);
    EXPECT_EQ(r->summary["link"]["setpoints_executed"], r->summary["link"]["setpoints_sent"]) << explain(*r);
    EXPECT_EQ(r->summary["machine"]["rejected"].get<std::uint64_t>(), 0u) << explain(*r);
  }
}

}  // namespace
}  // namespace telemill::testing
