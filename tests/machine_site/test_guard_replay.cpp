// The machine_site binary end to end: a slow, smooth, feasible stream that
// descends into the bump-ball sphere, written as CSV and replayed with
// --scene bump-ball in real time, is refused before the machine enters the
// part: the run ends in HOLD with the guard's reason, and the independent
// path monitor counts no stencil violation.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "guard_support.hpp"

namespace telemill::machine_site::test {
namespace {

nlohmann::json run_binary(const std::filesystem::path& dir, const std::string& extra) {
  const MachineProfile p = sherline();
  const auto csv = dir / "descent.csv";
  const auto summary = dir / "summary.json";
  {
    std::ofstream out(csv);
    out << format_setpoint_csv(descent_into_bump(p, 1.0, 0.6, 3.0, 6.0));
  }
  const std::string cmd = std::string(TELEMILL_MACHINE_SITE_BIN) + " --setpoints " + csv.string() + " --summary " +
                          summary.string() + " --log-level warn " + extra + " > " + (dir / "log.txt").string() +
                          " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << cmd;
  std::ifstream in(summary);
  std::stringstream ss;
  ss << in.rdbuf();
  return nlohmann::json::parse(ss.str());
}

TEST(GuardBinary, DescentIntoTheBumpIsRefusedBeforeItEntersThePart) {
  const auto dir = std::filesystem::temp_directory_path() / ("telemill-guard-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const nlohmann::json j = run_binary(dir, "--scene bump-ball");
  EXPECT_EQ(j["state"], "HOLD");
  const std::string reason(to_string(Reason::inside_stencil));
  EXPECT_EQ(j["reason"], reason);
  ASSERT_TRUE(j["counters"]["rejected"].contains(reason)) << j["counters"].dump();
  EXPECT_GE(j["counters"]["rejected"][reason].get<int>(), 1);
  EXPECT_EQ(j["counters"]["steps_lost"].get<int>(), 0);
  EXPECT_TRUE(j["monitor"]["stencil_checked"].get<bool>());
  EXPECT_EQ(j["monitor"]["stencil_violations"].get<int>(), 0);
  EXPECT_TRUE(j["guard"]["enabled"].get<bool>());
  EXPECT_GE(j["guard"]["refused"].get<int>(), 1);
  // The refusal is logged with the move.
  std::ifstream log(dir / "log.txt");
  std::stringstream ls;
  ls << log.rdbuf();
  EXPECT_NE(ls.str().find("part guard refused session 7"), std::string::npos) << ls.str();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace telemill::machine_site::test
