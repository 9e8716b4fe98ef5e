// One operator in control: a machine site and two operator stations as
// processes over real DDS. Station A drives; station B takes control while
// A's stream runs. The machine holds on A's path, B anchors where it rests
// and drives, A freezes its tool and observes. Nothing jumps, no step is
// lost, and B reports the hand-over time on its own clock.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

namespace fs = std::filesystem;

nlohmann::json load(const fs::path& p) {
  std::ifstream in(p);
  return in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
}

TEST(Handover, ASecondStationTakesControlWithoutAJump) {
  const fs::path out = fs::temp_directory_path() / ("telemill-it-" + std::to_string(::getpid()) + "-handover");
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string bin = bin_dir().string();
  const std::string domain = std::to_string(fresh_domain(501));
  const std::string link = " --link dds --insecure --domain " + domain + " --machine-id 1 --impair delay=100ms";
  const std::string station = bin + "/operator_station --task trace-bump --no-rt --expect-delay 100ms" + link;
  // A drives 20 s; B starts 9 s in, asks for control once its loops run,
  // and drives 8 s. The machine site stops after both.
  const std::string script =
      "set -u; " + bin + "/machine_site --scene bump-ball --playout-latency auto --summary " +
      (out / "machine.json").string() + link + " > " + (out / "machine.log").string() + " 2>&1 & M=$!; " + station +
      " --duration 20 --summary " + (out / "a.json").string() + " > " + (out / "a.log").string() +
      " 2>&1 & A=$!; sleep 9; " + station + " --take-control --duration 8 --summary " + (out / "b.json").string() +
      " > " + (out / "b.log").string() + " 2>&1; B=$?; wait $A; kill -TERM $M; wait $M; exit $B";
  const int rc = std::system(("bash -c '" + script + "'").c_str());
  const auto why = [&] {
    return "rc " + std::to_string(rc) + "\nmachine log:\n" + tail_of(out / "machine.log") + "\nA log:\n" +
           tail_of(out / "a.log") + "\nB log:\n" + tail_of(out / "b.log");
  };
  const nlohmann::json m = load(out / "machine.json");
  const nlohmann::json a = load(out / "a.json");
  const nlohmann::json b = load(out / "b.json");
  ASSERT_TRUE(m.is_object() && a.is_object() && b.is_object()) << why();

  // The machine: held once for the hand-over, then ran B's session, which
  // opened exactly where it rested.
  const auto& rej = m["counters"]["rejected"];
  EXPECT_FALSE(rej.contains("stream does not start at the machine position")) << why();
  EXPECT_EQ(m["counters"]["steps_lost"].get<std::uint64_t>(), 0u) << why();
  EXPECT_EQ(m["monitor"]["stencil_violations"].get<std::uint64_t>(), 0u) << why();
  EXPECT_EQ(m["monitor"]["limit_violations"].get<std::uint64_t>(), 0u) << why();
  EXPECT_GE(m["counters"]["holds"].get<std::uint64_t>(), 1u) << why();
  // A saw another station take control and observed from then on.
  EXPECT_EQ(a["analysis"]["holds_by_cause"]["other_station"].get<std::uint64_t>(), 1u) << why();
  EXPECT_EQ(a["analysis"]["recoveries"].get<std::uint64_t>(), 0u) << why();
  // B drove: its setpoints were executed, its session is the machine's last.
  EXPECT_GT(b["analysis"]["setpoints_sent"].get<std::uint64_t>(), 100u) << why();
  const double handover_s = b["handover_s"].get<double>();
  EXPECT_GT(handover_s, 0.0) << why();
  std::printf("[ measured ] hand-over at 100 ms one way: %.3f s from request to the machine running B's session\n",
              handover_s);
}

}  // namespace
}  // namespace telemill::testing
