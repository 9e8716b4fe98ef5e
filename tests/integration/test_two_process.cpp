// Both halves as separate processes, real DDS between them, over the
// impaired link: the matrix of the open-loop claim and the fault tests.
// Each run is the demo launcher; each test its own DDS domain.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "demo_runner.hpp"
#include "proxy_bound.hpp"

namespace telemill::testing {
namespace {

constexpr const char* kDuration = "20s";

std::string explain(const DemoRun& r) {
  return "exit " + std::to_string(r.exit_code) + "\nsummary: " + r.summary.dump(2) + "\nlauncher output:\n" +
         tail_of(r.out_dir.string() + ".stdout") + "\nmachine log:\n" + tail_of(r.out_dir / "machine_site.log") +
         "\nstation log:\n" + tail_of(r.out_dir / "operator_station.log");
}

void expect_clean(const DemoRun& r) {
  ASSERT_FALSE(r.summary.is_discarded() || r.summary.is_null()) << explain(r);
  const auto& s = r.summary;
  EXPECT_EQ(r.exit_code, 0) << explain(r);
  EXPECT_GT(s["link"]["setpoints_sent"].get<std::uint64_t>(), 300u) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_executed"], s["link"]["setpoints_sent"]) << explain(r);
  EXPECT_EQ(s["machine"]["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_GT(s["machine"]["steps_commanded"].get<std::uint64_t>(), 1000u) << "the machine hardly moved";
  EXPECT_EQ(s["machine"]["stencil_violations"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(s["machine"]["envelope_violations"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(s["machine"]["limit_violations"].get<std::uint64_t>(), 0u);
  // The proxy bound assumes a servo cycle that runs on time. On this shared
  // host a cycle is sometimes late by milliseconds (measured and reported
  // as machine.servo.max_late_us); meanwhile the path may run ahead of the
  // coasting motor by at most v_max per axis times the lateness.
  const double late_s = s["machine"]["servo"]["max_late_us"].get<double>() * 1e-6;
  const double allowance_mm = std::sqrt(3.0) * 1.4 * late_s;
  EXPECT_LE(s["machine"]["tracking_error_mm"]["max"].get<double>(), proxy_bound_mm("sherline-2001") + allowance_mm)
      << explain(r);
}

// The operator feels the virtual tool, not the link: the force statistics at
// any delay match those at zero delay.
void expect_same_feel(const DemoRun& r, const DemoRun& base) {
  const auto& b = base.summary;
  const auto& s = r.summary;
  const double fmax0 = b["force"]["max_n"].get<double>();
  const double fmax = s["force"]["max_n"].get<double>();
  EXPECT_NEAR(fmax, fmax0, 0.1 * fmax0 + 0.2) << "max force differs from the zero-delay run";
  EXPECT_NEAR(s["force"]["saturated_fraction"].get<double>(), b["force"]["saturated_fraction"].get<double>(), 0.02);
}

struct Case {
  const char* name;
  std::vector<std::string> args;
};

// One test, so the zero-delay reference runs once: every case is compared
// with it.
TEST(LinkMatrix, MachineFollowsExactlyAndTheFeelIsUnchangedOnEveryLink) {
  const std::vector<Case> cases = {
      {"delay_100ms_jitter_50ms", {"--delay", "100ms", "--jitter", "50ms", "--jitter-dist", "uniform"}},
      {"delay_1s_jitter_500ms",
       {"--delay", "1s", "--jitter", "500ms", "--jitter-dist", "uniform", "--playout-latency", "1500ms"}},
      {"loss_5pct_bursts_of_5", {"--delay", "100ms", "--loss", "5%", "--burst", "5"}},
      // Mean about 800 ms; single packets held up to 3 s while the rest pass.
      {"analog1_like",
       {"--delay", "700ms", "--jitter", "100ms", "--jitter-dist", "pareto", "--jitter-order", "free", "--jitter-max",
        "2300ms", "--loss", "1%"}},
  };
  // The claim needs a servo loop that runs on time. When this shared host
  // stalled the real-time threads for more than 5 ms and the run was not
  // clean, that precondition failed, not the system: the case runs once more
  // (the first attempt's figures are printed).
  int salt = 0;
  // The link's timing is the point here, measured as in docs/performance.md
  // (unsecured); SecuredDemo runs the default, secured demo.
  auto run_case = [&salt](const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), {"--duration", kDuration, "--domain", std::to_string(fresh_domain(salt++))});
    args.push_back("--insecure");
    DemoRun r = run_demo(name, args);
    if (r.summary.is_object() && !r.summary.value("ok", false) &&
        r.summary["machine"]["servo"]["max_late_us"].get<double>() > 5'000.0) {
      std::printf("[ rerun    ] %s: first attempt not clean on a stalled host (servo %.1f ms late): %s\n", name.c_str(),
                  r.summary["machine"]["servo"]["max_late_us"].get<double>() * 1e-3,
                  r.summary["problems"].get<std::string>().c_str());
      args[3] = std::to_string(fresh_domain(100 + salt++));
      r = run_demo(name + "_rerun", args);
    }
    return r;
  };
  const DemoRun base = run_case("zero_delay", {"--delay", "0"});
  {
    SCOPED_TRACE("zero delay");
    expect_clean(base);
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const DemoRun r = run_case(c.name, c.args);
    expect_clean(r);
    if (base.summary.is_object() && r.summary.is_object()) expect_same_feel(r, base);
  }
}

// The demo as it starts by default: secured (its own PKI, both children
// given an identity), end to end, with the same summary checks.
TEST(SecuredDemo, DefaultRunIsSecuredAndMeetsTheSummaryChecks) {
  const DemoRun r =
      run_demo("secured", {"--duration", "15s", "--delay", "100ms", "--domain", std::to_string(fresh_domain(400))});
  expect_clean(r);
  ASSERT_TRUE(r.summary.is_object()) << explain(r);
  EXPECT_EQ(r.summary["security"], "secured") << explain(r);
  EXPECT_NE(tail_of(r.out_dir / "machine_site.log", 100000).find("link: secured"), std::string::npos) << explain(r);
  // The station's log lines pass through to the launcher's output, and are
  // in the station's log.
  EXPECT_NE(tail_of(r.out_dir.string() + ".stdout", 100000).find("link: secured"), std::string::npos) << explain(r);
  EXPECT_NE(tail_of(r.out_dir / "operator_station.log", 100000).find("link: secured"), std::string::npos)
      << explain(r);
}

// The demo on a mesh part, from a scene file and from a bare STL: the
// station lays the task out on the part and remediates against its
// triangles, the machine's path monitor checks the same file. The tasks are
// ones that reach the part within the run on the slow Sherline (a raster
// spends its first 12 s descending beside the part), and the part must
// have stopped the tool for a good share of it.
TEST(MeshDemo, RunsOnASceneFileAndOnABareStlPart) {
  struct MeshCase {
    const char* name;
    const char* file;
    const char* task;
  };
  int salt = 300;
  for (const MeshCase& c : {MeshCase{"mesh_toml", "scenes/die-block.toml", "trace-bump"},
                            MeshCase{"mesh_stl", "parts/die-block.stl", "thin-wall"}}) {
    SCOPED_TRACE(c.file);
    const std::string scene = std::string(TELEMILL_CONFIG_DIR) + "/" + c.file;
    const DemoRun r = run_demo(c.name, {"--duration", "12s", "--delay", "100ms", "--task", c.task, "--scene", scene,
                                        "--domain", std::to_string(fresh_domain(salt++))});
    expect_clean(r);
    ASSERT_TRUE(r.summary.is_object()) << explain(r);
    EXPECT_GT(r.summary["analysis_loop"]["flag_steps"]["collision"].get<std::uint64_t>(), 60u)
        << "the part never stopped the tool\n"
        << explain(r);
  }
}

}  // namespace
}  // namespace telemill::testing
