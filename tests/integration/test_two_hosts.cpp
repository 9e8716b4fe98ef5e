// The demo on two hosts made of network namespaces (deploy/netns): the
// machine site and the operator station each in its own namespace, over UDP
// only, discovering each other by unicast peers with multicast off; once on
// one LAN (a veth pair) and once across a router between two subnets, where
// multicast could not reach. The same summary checks as the loopback demo,
// and the heartbeat round trip, which needs no common clock.
// Skipped where namespaces cannot be made (not root, no `ip netns`).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "demo_runner.hpp"
#include "proxy_bound.hpp"

namespace telemill::testing {
namespace {

constexpr double kDelayMs = 100.0;

// Why namespaces cannot be made here, or "" when they can.
std::string netns_unavailable() {
  if (::geteuid() != 0) return "needs root to make network namespaces";
  if (std::system("ip netns list > /dev/null 2>&1") != 0) return "'ip netns' is not available";
  const std::string probe = "tm-probe-" + std::to_string(::getpid());
  if (std::system(("ip netns add " + probe + " > /dev/null 2>&1").c_str()) != 0) {
    return "'ip netns add' is refused here (no CAP_SYS_ADMIN in this container?)";
  }
  (void)std::system(("ip netns del " + probe + " > /dev/null 2>&1").c_str());
  return {};
}

DemoRun run_netns(const std::string& mode, const std::string& tag, const std::vector<std::string>& demo_args) {
  DemoRun r;
  r.out_dir = std::filesystem::temp_directory_path() / ("telemill-it-" + std::to_string(::getpid()) + "-" + mode);
  std::filesystem::remove_all(r.out_dir);
  std::string cmd = std::string(TELEMILL_SOURCE_DIR) + "/deploy/netns " + mode + " --tag " + tag + " --bin '" +
                    bin_dir().string() + "' -- --quiet --out '" + r.out_dir.string() + "'";
  for (const auto& a : demo_args) cmd += " '" + a + "'";
  cmd += " > '" + r.out_dir.string() + ".stdout' 2>&1";
  const int rc = std::system(cmd.c_str());
  r.exit_code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::ifstream in(r.out_dir / "summary.json");
  if (in) r.summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  return r;
}

std::string explain(const DemoRun& r) {
  return "exit " + std::to_string(r.exit_code) + "\nsummary: " + r.summary.dump(2) + "\noutput:\n" +
         tail_of(r.out_dir.string() + ".stdout") + "\nmachine log:\n" + tail_of(r.out_dir / "machine_site.log") +
         "\nstation log:\n" + tail_of(r.out_dir / "operator_station.log");
}

bool namespace_left(const std::string& tag) {
  for (const char* side : {"tm-op-", "tm-mill-", "tm-rt-"}) {
    if (std::filesystem::exists(std::filesystem::path("/run/netns") / (side + tag))) return true;
  }
  return false;
}

void expect_clean_across_hosts(const DemoRun& r) {
  ASSERT_FALSE(r.summary.is_discarded() || r.summary.is_null()) << explain(r);
  const auto& s = r.summary;
  EXPECT_EQ(r.exit_code, 0) << explain(r);
  // 5 s of the task at the profile's 30 Hz, less the start.
  EXPECT_GT(s["link"]["setpoints_sent"].get<std::uint64_t>(), 100u) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_EQ(s["link"]["setpoints_executed"], s["link"]["setpoints_sent"]) << explain(r);
  EXPECT_EQ(s["machine"]["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  EXPECT_GT(s["machine"]["steps_commanded"].get<std::uint64_t>(), 500u) << "the machine hardly moved";
  EXPECT_EQ(s["machine"]["stencil_violations"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(s["machine"]["envelope_violations"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(s["machine"]["limit_violations"].get<std::uint64_t>(), 0u);
  // As in the loopback tests: a late servo cycle lets the path run ahead of
  // the coasting motor by at most v_max per axis times the lateness.
  const double late_s = s["machine"]["servo"]["max_late_us"].get<double>() * 1e-6;
  EXPECT_LE(s["machine"]["tracking_error_mm"]["max"].get<double>(),
            proxy_bound_mm("sherline-2001") + std::sqrt(3.0) * 1.4 * late_s)
      << explain(r);
  // The heartbeat ping crosses the injected delay twice, so it cannot be
  // shorter; the peer's holding time (up to a 50 ms heartbeat period) is
  // subtracted, so the median stays far below 2 x delay + one period.
  for (const char* side : {"round_trip_ms", "round_trip_ms_at_machine"}) {
    SCOPED_TRACE(side);
    const auto& rt = s["link"][side];
    EXPECT_GT(rt["count"].get<std::uint64_t>(), 50u) << explain(r);
    EXPECT_GE(rt["p50"].get<double>(), 2 * kDelayMs) << explain(r);
    EXPECT_LT(rt["p50"].get<double>(), 2 * kDelayMs + 20.0) << explain(r);
  }
}

class TwoHosts : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string why = netns_unavailable();
    if (!why.empty()) GTEST_SKIP() << why;
  }
};

TEST_F(TwoHosts, DemoAcrossTwoNamespacesByUnicastPeers) {
  const std::string tag = "it" + std::to_string(::getpid()) + "l";
  const DemoRun r = run_netns("two", tag, {"--duration", "5s", "--delay", "100ms", "--domain", "7"});
  expect_clean_across_hosts(r);
  EXPECT_FALSE(namespace_left(tag)) << "deploy/netns left a namespace behind";
}

TEST_F(TwoHosts, DemoAcrossARouterBetweenTwoSubnets) {
  const std::string tag = "it" + std::to_string(::getpid()) + "r";
  const DemoRun r = run_netns("router", tag, {"--duration", "5s", "--delay", "100ms", "--domain", "8"});
  expect_clean_across_hosts(r);
  EXPECT_FALSE(namespace_left(tag)) << "deploy/netns left a namespace behind";
}

// A failing run still removes what it made: the launcher is refused an
// option after the namespaces exist.
TEST_F(TwoHosts, NamespacesAreRemovedAfterAFailedRun) {
  const std::string tag = "it" + std::to_string(::getpid()) + "f";
  const DemoRun r = run_netns("router", tag, {"--duration", "nonsense"});
  EXPECT_NE(r.exit_code, 0) << explain(r);
  EXPECT_NE(tail_of(r.out_dir.string() + ".stdout").find("--duration"), std::string::npos) << explain(r);
  EXPECT_FALSE(namespace_left(tag)) << "deploy/netns left a namespace behind";
}

}  // namespace
}  // namespace telemill::testing
