#pragma once
// Runs the demo launcher (real DDS between a real machine_site process and a
// real operator_station process) and returns its merged summary.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace telemill::testing {

struct DemoRun {
  int exit_code{-1};
  nlohmann::json summary;
  std::filesystem::path out_dir;
};

inline std::filesystem::path bin_dir() {
  return std::filesystem::canonical("/proc/self/exe").parent_path();
}

// Each call gets its own DDS domain so tests cannot hear each other.
inline int fresh_domain(int salt) {
  return 20 + (static_cast<int>(::getpid()) * 7 + salt * 13) % 200;
}

inline DemoRun run_demo(const std::string& name, const std::vector<std::string>& args) {
  DemoRun r;
  r.out_dir = std::filesystem::temp_directory_path() / ("telemill-it-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(r.out_dir);
  // The demo is secured by default; its credentials are made once per test
  // process, outside the source tree.
  const auto pki = std::filesystem::temp_directory_path() / ("telemill-it-pki-" + std::to_string(::getpid()));
  std::string cmd =
      (bin_dir() / "telemill-demo").string() + " --quiet --out " + r.out_dir.string() + " --pki " + pki.string();
  for (const auto& a : args) cmd += " '" + a + "'";
  cmd += " > " + (r.out_dir.string() + ".stdout") + " 2>&1";
  const int rc = std::system(cmd.c_str());
  r.exit_code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::ifstream in(r.out_dir / "summary.json");
  if (in) r.summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  return r;
}

inline std::string tail_of(const std::filesystem::path& p, std::size_t n = 4000) {
  std::ifstream in(p);
  if (!in) return "(no " + p.string() + ")";
  std::ostringstream os;
  os << in.rdbuf();
  const std::string s = os.str();
  return s.size() > n ? s.substr(s.size() - n) : s;
}

}  // namespace telemill::testing
