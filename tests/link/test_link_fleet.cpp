// bench_fleet's functional facts on a small fleet (4 machine sites, 2
// stations, real processes and DDS): every process connects, and every
// station hears each of its machines in the window, with simple discovery
// and through the Discovery Server; and its options are refused by name.
// No timing is checked.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace {

struct BenchRun {
  int exit_code{-1};
  std::string out;
};

BenchRun run(const std::string& args) {
  BenchRun r;
  const std::string cmd = std::string(TELEMILL_BENCH_FLEET) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

nlohmann::json small_fleet(const char* mode, int domain) {
  const BenchRun r = run(std::string("--sites 4 --stations 2 --duration 2s --discovery-timeout 40s --json --mode ") +
                         mode + " --domain " + std::to_string(domain));
  EXPECT_EQ(r.exit_code, 0) << r.out;
  const auto start = r.out.find('[');
  if (start == std::string::npos) {
    ADD_FAILURE() << "no JSON in: " << r.out;
    return {};
  }
  return nlohmann::json::parse(r.out.substr(start));
}

void expect_connected_and_heard(const nlohmann::json& runs, const char* mode) {
  ASSERT_EQ(runs.size(), 1u);
  const auto& j = runs[0];
  EXPECT_EQ(j["mode"], mode);
  EXPECT_TRUE(j["ok"].get<bool>()) << j["problems"].dump();
  EXPECT_EQ(j["site"]["connected"], 4);
  EXPECT_EQ(j["station"]["connected"], 2);
  EXPECT_EQ(j["site"]["exited_early"], 0);
  EXPECT_EQ(j["machines_silent_in_window"], 0);
  ASSERT_EQ(j["station_rates"].size(), 2u);
  for (const auto& s : j["station_rates"]) {
    EXPECT_EQ(s["machines"], 2);
    EXPECT_GT(s["min_machine_hz"].get<double>(), 0.0);
    EXPECT_EQ(s["refused"], 0);
  }
}

}  // namespace

TEST(LinkFleet, SmallFleetConnectsWithSimpleDiscovery) {
  const auto runs = small_fleet("simple", 74);
  expect_connected_and_heard(runs, "simple");
  EXPECT_FALSE(runs[0].contains("server"));
}

TEST(LinkFleet, SmallFleetConnectsThroughTheDiscoveryServer) {
  const auto runs = small_fleet("server", 75);
  expect_connected_and_heard(runs, "server");
  ASSERT_TRUE(runs[0].contains("server"));
  EXPECT_EQ(runs[0]["server"]["connected"], 1);
}

// A client pointed at a server that is not there finds nobody: server mode
// does go through the server, not around it by multicast.
TEST(LinkFleet, ClientsWithoutTheirServerFindNobody) {
  const std::string exe = TELEMILL_BENCH_FLEET;
  const std::string env = "ROS_DISCOVERY_SERVER=127.0.0.1:7399 ";
  const std::string cmd = "(sleep 4 | " + env + exe + " --child site --domain 76 --machine-id 1 & sleep 4 | " + env +
                          exe + " --child station --domain 76 --machines 1; wait)";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  std::array<char, 512> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  EXPECT_EQ(pclose(p), 0);
  EXPECT_EQ(out.find("CONNECTED"), std::string::npos) << out;
  // The same pair without the variable connects (so the check can fail).
  const std::string plain = "(sleep 4 | " + exe + " --child site --domain 76 --machine-id 1 & sleep 4 | " + exe +
                            " --child station --domain 76 --machines 1; wait)";
  p = popen(plain.c_str(), "r");
  ASSERT_NE(p, nullptr);
  out.clear();
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  EXPECT_EQ(pclose(p), 0);
  EXPECT_NE(out.find("CONNECTED"), std::string::npos) << out;
}

TEST(LinkFleet, BadOptionsAreNamed) {
  struct Case {
    const char* args;
    const char* names;
  };
  for (const Case c :
       {Case{"--sites 0", "--sites"}, Case{"--sites 2.5", "--sites"}, Case{"--stations 5 --sites 4", "--stations"},
        Case{"--mode fast", "--mode"}, Case{"--duration 10", "--duration"}, Case{"--duration 0.5s", "--duration"},
        Case{"--domain 232", "--domain"}, Case{"--frobnicate", "--frobnicate"}, Case{"--sites", "--sites"}}) {
    const BenchRun r = run(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.out;
    EXPECT_NE(r.out.find(c.names), std::string::npos) << c.args << ": " << r.out;
  }
}
