// The demo launcher's handling of bad input: what only the launcher can
// check fails before any child starts, naming the demo's option; a half that
// fails on input only it checks ends the demo with that half's own error.
// Each run stops within seconds (nothing drives the machine).

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int exit_code;
  std::string output;     // stdout and stderr of the launcher
  std::string last_line;  // its last non-empty line
  fs::path out_dir;
};

Outcome demo(const std::string& name, std::vector<std::string> args) {
  args.insert(args.end(), {"--insecure", "--duration", "5s", "--delay", "10ms", "--domain",
                           std::to_string(fresh_domain(static_cast<int>(name.size())))});
  const DemoRun r = run_demo(name, args);
  Outcome o{r.exit_code, tail_of(r.out_dir.string() + ".stdout", 100000), "", r.out_dir};
  std::string s = o.output;
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  const std::size_t nl = s.find_last_of('\n');
  o.last_line = nl == std::string::npos ? s : s.substr(nl + 1);
  return o;
}

TEST(DemoLauncher, AnUnwritableSummaryFailsBeforeTheRun) {
  const Outcome o = demo("summary-dir", {"--summary", "/no-such-dir-of-telemill/summary.json"});
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_EQ(o.last_line,
            "telemill demo: --summary /no-such-dir-of-telemill/summary.json: cannot be written: directory "
            "/no-such-dir-of-telemill does not exist")
      << o.output;
  EXPECT_FALSE(fs::exists(o.out_dir / "machine_site.log")) << "a child was started";
  const Outcome d = demo("summary-is-dir", {"--summary", fs::temp_directory_path().string()});
  EXPECT_EQ(d.exit_code, 2) << d.output;
  EXPECT_NE(d.last_line.find("is a directory; give a file name"), std::string::npos) << d.output;
}

TEST(DemoLauncher, RatesAndTheFlatModelAreCheckedByTheirOptions) {
  struct Case {
    std::vector<std::string> args;
    std::string error;
  };
  const std::vector<Case> cases = {
      {{"--analysis-rate-hz", "2000"}, "telemill demo: --analysis-rate-hz: 2000: must be in (0, 1000] Hz"},
      {{"--haptic-rate-hz", "50"}, "telemill demo: --haptic-rate-hz: 50: must be in [100, 10000] Hz"},
      {{"--haptic-rate-hz", "500", "--analysis-rate-hz", "800"},
       "telemill demo: --analysis-rate-hz: 800: must not exceed haptic_rate_hz"},
      {{"--flat-model", "approx"}, "telemill demo: --flat-model: 'approx': must be 'exact' or 'thesis'"},
      {{"--flat-model", "thesis"}, "telemill demo: --flat-model thesis: Appendix B.2 approximates a flat end mill"},
      {{"--flat-model", "thesis", "--scene", "plane"}, "scene 'plane' has no bump"},
      {{"--device", "no-such-device"}, "telemill demo: --device: "},
  };
  int k = 0;
  for (const Case& c : cases) {
    const Outcome o = demo("choice-" + std::to_string(k++), c.args);
    EXPECT_EQ(o.exit_code, 2) << o.output;
    EXPECT_NE(o.last_line.find(c.error), std::string::npos) << "wanted: " << c.error << "\ngot:\n" << o.output;
    EXPECT_FALSE(fs::exists(o.out_dir / "machine_site.log")) << "a child was started for " << c.error;
  }
}

TEST(DemoLauncher, AMachineSiteThatFailsEndsTheDemoWithItsOwnError) {
  const Outcome o = demo("machine-fails", {"--playout-latency", "soon"});
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_EQ(o.last_line.rfind("telemill demo: the machine site stopped (exit 1) while the operator station ran: "
                              "--playout-latency",
                              0),
            0u)
      << o.output;
  EXPECT_NE(o.last_line.find("soon"), std::string::npos) << o.output;
  EXPECT_NE(o.last_line.find("machine_site.log)"), std::string::npos) << o.output;
}

TEST(DemoLauncher, AnOperatorStationThatFailsEndsTheDemoWithItsOwnError) {
  const Outcome o = demo("station-fails", {"--contact", "slippy"});
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_EQ(o.last_line,
            "telemill demo: the operator station stopped (exit 2) before its run: operator_station: contact: "
            "'slippy': must be 'sliding' or 'sticking' (log: " +
                (o.out_dir / "operator_station.log").string() + ")")
      << o.output;
}

}  // namespace
}  // namespace telemill::testing
