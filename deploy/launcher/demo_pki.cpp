#include "demo_pki.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <vector>

namespace fs = std::filesystem;

namespace telemill::demo {

namespace {

// Runs deploy/pki with arguments (no shell: paths may hold anything);
// returns its exit code and what it printed.
int run_pki(const std::vector<std::string>& args, std::string& output) {
  // Each word single-quoted for popen's shell, a quote inside as '\''.
  auto quote = [](std::string& cmd, const std::string& word) {
    cmd.append(" '");
    for (char c : word) {
      if (c == '\'') {
        cmd.append("'\\''");
      } else {
        cmd.push_back(c);
      }
    }
    cmd.push_back('\'');
  };
  std::string cmd;
  quote(cmd, std::string(TELEMILL_DEPLOY_DIR) + "/pki");
  for (const auto& a : args) quote(cmd, a);
  cmd.append(" 2>&1");
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) throw std::runtime_error("cannot run " + std::string(TELEMILL_DEPLOY_DIR) + "/pki");
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) output += buf;
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

class DirLock {
 public:
  explicit DirLock(const fs::path& file) : fd_(::open(file.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644)) {
    if (fd_ < 0 || ::flock(fd_, LOCK_EX) != 0) throw std::runtime_error("cannot lock " + file.string());
  }
  ~DirLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_;
};

}  // namespace

DemoIdentities demo_identities(std::uint32_t machine_id) {
  const std::string m = std::to_string(machine_id);
  DemoIdentities ids{"demo-station-m", "demo-machine-m"};
  ids.station.append(m);
  ids.machine.append(m);
  return ids;
}

DemoIdentities ensure_demo_pki(const fs::path& dir, std::uint32_t machine_id) {
  fs::create_directories(dir);
  DirLock lock(dir / ".demo.lock");
  auto pki = [&](const std::vector<std::string>& args) {
    std::string out;
    if (run_pki(args, out) != 0) throw std::runtime_error("deploy/pki " + args.front() + " failed: " + out);
  };
  if (!fs::exists(dir / "ca" / "identity_ca.key")) pki({"init", dir.string()});
  const DemoIdentities ids = demo_identities(machine_id);
  const std::string id = std::to_string(machine_id);
  if (!fs::exists(dir / "identities" / ids.station)) {
    pki({"add", dir.string(), "--role", "station", "--name", ids.station, "--machines", id});
  }
  if (!fs::exists(dir / "identities" / ids.machine)) {
    pki({"add", dir.string(), "--role", "machine", "--name", ids.machine, "--machines", id});
  }
  return ids;
}

}  // namespace telemill::demo
