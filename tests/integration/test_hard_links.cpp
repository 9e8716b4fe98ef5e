// Long and loaded links, both halves as processes over real DDS: the
// station must ride out what such a link does to it (heartbeats held back
// for seconds, a host too busy to run everything on time) and recover from
// every hold by itself, so that the machine executes at least 99 % of what
// was sent.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

std::string explain(const DemoRun& r) {
  return "exit " + std::to_string(r.exit_code) + "\nsummary: " + r.summary.dump(2) + "\nlauncher output:\n" +
         tail_of(r.out_dir.string() + ".stdout") + "\nmachine log:\n" + tail_of(r.out_dir / "machine_site.log") +
         "\nstation log:\n" + tail_of(r.out_dir / "operator_station.log");
}

nlohmann::json station_summary(const DemoRun& r) {
  std::ifstream in(r.out_dir / "station_summary.json");
  return in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
}

// Busy processes beside the demo, each ending by itself after `seconds`.
class BusyNeighbours {
 public:
  BusyNeighbours(int n, int seconds) {
    for (int i = 0; i < n; ++i) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
        volatile unsigned long x = 0;
        while (std::chrono::steady_clock::now() < end) x = x + 1;
        ::_exit(0);
      }
      if (pid > 0) pids_.push_back(pid);
    }
  }
  ~BusyNeighbours() {
    for (pid_t p : pids_) {
      ::kill(p, SIGKILL);
      ::waitpid(p, nullptr, 0);
    }
  }
  BusyNeighbours(const BusyNeighbours&) = delete;
  BusyNeighbours& operator=(const BusyNeighbours&) = delete;

 private:
  std::vector<pid_t> pids_;
};

void expect_executes_99_percent(const DemoRun& r) {
  ASSERT_TRUE(r.summary.is_object()) << explain(r);
  const auto& s = r.summary;
  const auto sent = s["link"]["setpoints_sent"].get<std::uint64_t>();
  const auto executed = s["link"]["setpoints_executed"].get<std::uint64_t>();
  EXPECT_GT(sent, 600u) << explain(r);
  EXPECT_GE(static_cast<double>(executed), 0.99 * static_cast<double>(sent)) << explain(r);
  EXPECT_EQ(s["machine"]["steps_lost"].get<std::uint64_t>(), 0u) << explain(r);
  for (const char* v : {"stencil_violations", "envelope_violations", "limit_violations"}) {
    EXPECT_EQ(s["machine"][v].get<std::uint64_t>(), 0u) << v << "\n" << explain(r);
  }
  const nlohmann::json st = station_summary(r);
  ASSERT_TRUE(st.is_object()) << explain(r);
  EXPECT_EQ(st["analysis"]["recoveries"], st["analysis"]["holds_seen"]) << "a hold not recovered\n" << explain(r);
  EXPECT_EQ(st["analysis"]["awaiting_operator"].get<std::string>(), "") << explain(r);
}

// Three seconds one way with one second of jitter, in order (a queueing
// link): heartbeats are held back for seconds at a time.
TEST(HardLinks, ThreeSecondsWithOneSecondOfJitter) {
  const DemoRun r = run_demo("3s_1s", {"--duration", "30s", "--delay", "3s", "--jitter", "1s", "--domain",
                                       std::to_string(fresh_domain(401))});
  expect_executes_99_percent(r);
}

// Half a second, 100 ms of jitter, 3 % loss, and two busy processes beside
// the demo on this 2-core host.
TEST(HardLinks, HalfASecondLossyOnALoadedHost) {
  BusyNeighbours busy(2, 60);
  const DemoRun r = run_demo("500ms_loaded", {"--duration", "30s", "--delay", "500ms", "--jitter", "100ms", "--loss",
                                              "0.03", "--seed", "1", "--domain", std::to_string(fresh_domain(402))});
  expect_executes_99_percent(r);
}

}  // namespace
}  // namespace telemill::testing
