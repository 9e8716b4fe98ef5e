#pragma once
// What the tests against a running machine site share: a scratch directory,
// credentials made by deploy/pki, and the scenario itself (a machine_site
// and a legitimate station streaming, for a stranger to be tried against).
// The including test defines TELEMILL_DEPLOY_DIR, TELEMILL_MACHINE_SITE and
// TELEMILL_LINK_PEER.

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_support.hpp"

namespace telemill::link::test {

inline std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// deploy/pki with `args`, quietly; its exit status.
inline int pki(const std::string& args) {
  const std::string cmd = std::string(TELEMILL_DEPLOY_DIR) + "/pki " + args + " > /dev/null 2>&1";
  return std::system(cmd.c_str());
}

// A machine_site (machine id 1, its summary written to `summary`) and a
// station peer streaming session 1, 6000 setpoints at 1 kHz, each with its
// credentials. streaming() once the station has met the machine: start the
// stranger then, and finish() after it.
class MachineAndStation {
 public:
  MachineAndStation(const std::filesystem::path& summary, const std::string& domain,
                    const std::vector<std::string>& machine_creds, const std::vector<std::string>& station_creds)
      : summary_(summary), machine_(machine_args(domain, summary, machine_creds)) {
    if (!machine_.started()) return;
    // Its log is drained all along, so a full pipe can never stall it.
    drainer_ = std::thread([this] {
      using namespace std::chrono_literals;
      while (drain_.load()) (void)machine_.wait_line("\x01never", 100ms);
    });
    std::vector<std::string> sargs{
        TELEMILL_LINK_PEER, "--role", "station",  "--domain", domain,           "--count", "6000", "--rate", "1000",
        "--session",        "1",      "--linger", "1",        "--peer-timeout", "60"};
    sargs.insert(sargs.end(), station_creds.begin(), station_creds.end());
    station_.emplace(sargs);
    streaming_ = !station_->wait_line("PEER_ALIVE 1", std::chrono::seconds(60)).empty();
  }
  ~MachineAndStation() { stop_draining(); }
  MachineAndStation(const MachineAndStation&) = delete;
  MachineAndStation& operator=(const MachineAndStation&) = delete;

  bool streaming() const { return streaming_; }

  // The station's "STATION ..." line once it is done; then the machine is
  // stopped and its summary read (null when it wrote none).
  std::string finish() {
    if (!station_) return {};
    const std::string done = station_->wait_line("STATION", std::chrono::seconds(40));
    stop_draining();
    machine_.kill_now(SIGTERM);
    machine_summary_ = nlohmann::json::parse(read_all(summary_), nullptr, /*allow_exceptions=*/false);
    return done;
  }
  const nlohmann::json& machine_summary() const { return machine_summary_; }

 private:
  static std::vector<std::string> machine_args(const std::string& domain, const std::filesystem::path& summary,
                                               const std::vector<std::string>& creds) {
    std::vector<std::string> a{TELEMILL_MACHINE_SITE, "--link", "dds",       "--domain",      domain,
                               "--machine-id",        "1",      "--summary", summary.string()};
    a.insert(a.end(), creds.begin(), creds.end());
    return a;
  }
  void stop_draining() {
    drain_.store(false);
    if (drainer_.joinable()) drainer_.join();
  }

  std::filesystem::path summary_;
  Child machine_;
  std::optional<Child> station_;
  std::atomic<bool> drain_{true};
  std::thread drainer_;
  bool streaming_{false};
  nlohmann::json machine_summary_;
};

}  // namespace telemill::link::test
