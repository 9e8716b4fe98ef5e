// telemill-ctl against real machine sites over real, secured DDS: a
// standalone machine_site (sim backend) is listed with its state; enable and
// home are acked and change the listed state, and control taken of the free
// machine is handed back; while an operator station drives, another
// station's resume is refused with the reason and the owner, its hold is
// obeyed; an observer may list but not send, and sees only the machines it
// is granted; bad input is named. Credentials come from deploy/pki in a
// temporary directory. Domains 61-64.

#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "demo_runner.hpp"

namespace telemill::testing {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

fs::path scratch() {
  static const fs::path p = fs::temp_directory_path() / ("telemill-ctl-" + std::to_string(::getpid()));
  return p;
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct CmdResult {
  int rc{-1};
  std::string out;  // stdout and stderr
};

CmdResult run(const std::string& cmd) {
  static int n = 0;
  const fs::path f = scratch() / ("run-" + std::to_string(++n) + ".txt");
  const int rc = std::system((cmd + " > " + f.string() + " 2>&1").c_str());
  return CmdResult{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, read_all(f)};
}

// A background process with its output in a log; SIGTERM and reaped on scope exit.
class Process {
 public:
  Process(const std::string& cmd, const fs::path& log) : log_(log) {
    const std::string sh = "exec " + cmd + " > " + log.string() + " 2>&1";
    const char* argv[] = {"/bin/sh", "-c", sh.c_str(), nullptr};
    if (posix_spawn(&pid_, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) pid_ = -1;
  }
  ~Process() { stop(); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int st = 0;
    for (int i = 0; i < 100 && ::waitpid(pid_, &st, WNOHANG) == 0; ++i) std::this_thread::sleep_for(50ms);
    if (::waitpid(pid_, &st, WNOHANG) == 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &st, 0);
    }
    pid_ = -1;
  }
  std::string log() const { return tail_of(log_); }

 private:
  pid_t pid_{-1};
  fs::path log_;
};

int pki(const std::string& args) {
  return std::system((std::string(TELEMILL_DEPLOY_DIR) + "/pki " + args + " > /dev/null 2>&1").c_str());
}

std::string bin(const std::string& name) {
  return (bin_dir() / name).string();
}

class Ctl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(scratch());
    fs::create_directories(scratch());
    const std::string d = dir();
    ASSERT_EQ(pki("init " + d), 0);
    ASSERT_EQ(pki("add " + d + " --role machine --name mach-m1 --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role machine --name mach-m2 --machines 2"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name st-a --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name st-b --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role observer --name obs-m1 --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role observer --name obs-all --machines 1,2"), 0);
  }
  static void TearDownTestSuite() { fs::remove_all(scratch()); }
  static std::string dir() { return (scratch() / "pki").string(); }

  static std::string secured(const std::string& identity) { return " --security " + dir() + " --identity " + identity; }
  static std::string ctl(const std::string& identity, int domain) {
    return bin("telemill-ctl") + secured(identity) + " --domain " + std::to_string(domain);
  }
  static std::unique_ptr<Process> machine_site(int domain, int id) {
    const std::string m = std::to_string(id);
    return std::make_unique<Process>(bin("machine_site") + " --link dds --domain " + std::to_string(domain) +
                                         " --machine-id " + m + " --scene bump-ball" + secured("mach-m" + m),
                                     scratch() / ("machine-" + std::to_string(domain) + "-" + m + ".log"));
  }

  // The JSON listing, once it holds `count` machines (or after 30 s).
  static nlohmann::json listing(const std::string& identity, int domain, std::size_t count = 1) {
    nlohmann::json j;
    for (int attempt = 0; attempt < 10; ++attempt) {
      const CmdResult r = run(ctl(identity, domain) + " list --wait 3s --json");
      const auto start = r.out.find('{');
      j = start == std::string::npos ? nlohmann::json() : nlohmann::json::parse(r.out.substr(start), nullptr, false);
      if (j.is_object() && j["machines"].size() >= count) return j;
    }
    return j;
  }
  static nlohmann::json machine(const nlohmann::json& listing, int id) {
    for (const auto& m : listing["machines"]) {
      if (m["machine_id"].get<int>() == id) return m;
    }
    return nlohmann::json();
  }
};

TEST_F(Ctl, BadInputIsNamed) {
  const std::string c = bin("telemill-ctl");
  CmdResult r = run(c + " list");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("--security DIR --identity NAME"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--insecure"), std::string::npos) << r.out;
  r = run(c + " --insecure send 1 fly");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("unknown command 'fly': expected one of enable, home, hold, resume, estop, reset"),
            std::string::npos)
      << r.out;
  r = run(c + " --insecure send m1 enable");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("machine id 'm1': expected a whole number"), std::string::npos) << r.out;
  r = run(c + " --insecure send 0 enable");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("machine id '0'"), std::string::npos) << r.out;
  r = run(c + " --insecure send 1");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("command is required"), std::string::npos) << r.out;
  r = run(c + " --insecure send 1 home");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("home needs the position"), std::string::npos) << r.out;
  r = run(c + " --insecure send 1 home --at 1,2,x");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("--at '1,2,x': expected three numbers X,Y,Z in mm"), std::string::npos) << r.out;
  r = run(c + " --insecure send 1 enable --at 1,2,3");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("--at is for home only"), std::string::npos) << r.out;
  r = run(c + " --security " + dir() + " list");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("needs the identity to use (--identity NAME"), std::string::npos) << r.out;
  r = run(c + " --security " + dir() + " --identity nobody list");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("identities/nobody/cert.pem"), std::string::npos) << r.out;
  r = run(c + " --insecure --domain 64 send 1 enable --timeout 1s");
  EXPECT_EQ(r.rc, 3) << r.out;
  EXPECT_NE(r.out.find("no machine site 1 answered on DDS domain 64"), std::string::npos) << r.out;
}

TEST_F(Ctl, ListsAMachineSiteAndEnableThenHomeChangeItsState) {
  constexpr int kDomain = 61;
  auto m = machine_site(kDomain, 1);
  nlohmann::json l = listing("obs-m1", kDomain);
  nlohmann::json m1 = machine(l, 1);
  ASSERT_TRUE(m1.is_object()) << l.dump() << m->log();
  EXPECT_EQ(m1["state"], "DISABLED") << m1.dump();
  EXPECT_EQ(m1["owner"], "free") << m1.dump();
  EXPECT_EQ(l["partitions"], nlohmann::json::array({"telemill/m1"})) << l.dump();

  CmdResult r = run(ctl("st-a", kDomain) + " send 1 enable");
  EXPECT_EQ(r.rc, 0) << r.out << m->log();
  EXPECT_NE(r.out.find("machine 1: enable accepted; state NEEDS_HOME"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("handed control back"), std::string::npos) << r.out;
  m1 = machine(listing("obs-m1", kDomain), 1);
  EXPECT_EQ(m1["state"], "NEEDS_HOME") << m1.dump();
  EXPECT_EQ(m1["owner"], "free") << m1.dump();

  r = run(ctl("st-a", kDomain) + " send 1 home --at 40,20,20");
  EXPECT_EQ(r.rc, 0) << r.out << m->log();
  EXPECT_NE(r.out.find("machine 1: home accepted; state READY"), std::string::npos) << r.out;
  m1 = machine(listing("obs-m1", kDomain), 1);
  EXPECT_EQ(m1["state"], "READY") << m1.dump();
  EXPECT_EQ(m1["path_p_M"], nlohmann::json::array({40.0, 20.0, 20.0})) << m1.dump();
  EXPECT_TRUE(m1["at_rest"].get<bool>()) << m1.dump();

  // The machine is free again: another station's participant may command it.
  r = run(ctl("st-b", kDomain) + " send 1 home --at 10,5,5");
  EXPECT_EQ(r.rc, 0) << r.out;
  // A home outside the envelope is the machine's refusal, with its reason.
  r = run(ctl("st-b", kDomain) + " send 1 home --at 400,5,5");
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("home REFUSED: bad command"), std::string::npos) << r.out;
  // An observer may list, not send.
  r = run(ctl("obs-m1", kDomain) + " send 1 estop");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("grant no right to publish"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sending needs a station identity granted machine 1"), std::string::npos) << r.out;
  EXPECT_EQ(machine(listing("obs-m1", kDomain), 1)["state"], "READY");
}

TEST_F(Ctl, WhileAStationDrivesOthersMayHoldButNotResume) {
  constexpr int kDomain = 62;
  auto m = machine_site(kDomain, 1);
  Process station(bin("operator_station") + " --link dds --domain " + std::to_string(kDomain) +
                      " --machine-id 1 --task trace-bump --no-rt --duration 40" + secured("st-a"),
                  scratch() / "station-a.log");
  nlohmann::json m1;
  for (int i = 0; i < 30; ++i) {
    m1 = machine(listing("obs-m1", kDomain), 1);
    if (m1.is_object() && m1["state"] == "RUNNING") break;
  }
  ASSERT_TRUE(m1.is_object() && m1["state"] == "RUNNING") << m1.dump() << m->log() << station.log();
  const std::string owner = m1["owner"].get<std::string>();
  EXPECT_EQ(owner.rfind("0x", 0), 0u) << m1.dump();
  // A station drives: the machine measures its heartbeat round trip.
  EXPECT_TRUE(m1["rtt_ms"].is_number()) << m1.dump();

  CmdResult r = run(ctl("st-b", kDomain) + " send 1 resume");
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("resume REFUSED: from a writer that does not own the session"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("is controlled by participant " + owner), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("operator_station --take-control"), std::string::npos) << r.out;

  r = run(ctl("st-b", kDomain) + " send 1 hold");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("machine 1: hold accepted; state HOLD"), std::string::npos) << r.out;
  m1 = machine(listing("obs-m1", kDomain), 1);
  EXPECT_EQ(m1["state"], "HOLD") << m1.dump();
  EXPECT_EQ(m1["reason"], "feed hold") << m1.dump();
  EXPECT_EQ(m1["owner"], owner) << "a hold claims nothing: " << m1.dump();
}

TEST_F(Ctl, AnObserverListsOnlyTheMachinesItIsGranted) {
  constexpr int kDomain = 63;
  auto m1 = machine_site(kDomain, 1);
  auto m2 = machine_site(kDomain, 2);
  const nlohmann::json all = listing("obs-all", kDomain, 2);
  ASSERT_EQ(all["machines"].size(), 2u) << all.dump() << m1->log() << m2->log();
  EXPECT_EQ(all["partitions"], nlohmann::json::array({"telemill/m1", "telemill/m2"})) << all.dump();
  EXPECT_EQ(machine(all, 2)["state"], "DISABLED") << all.dump();
  // Granted machine 1 alone: machine 2 is on the domain, but not listed.
  const CmdResult r = run(ctl("obs-m1", kDomain) + " list --wait 3s --json");
  EXPECT_EQ(r.rc, 0) << r.out;
  const nlohmann::json one = nlohmann::json::parse(r.out.substr(r.out.find('{')), nullptr, false);
  ASSERT_TRUE(one.is_object()) << r.out;
  ASSERT_EQ(one["machines"].size(), 1u) << r.out;
  EXPECT_EQ(one["machines"][0]["machine_id"], 1) << r.out;
}

}  // namespace
}  // namespace telemill::testing
