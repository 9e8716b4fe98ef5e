#pragma once
// The benchmark's child processes: started with pipes on stdin and stdout,
// killed with the parent (PR_SET_PDEATHSIG), always reaped; and what /proc
// says about each.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace telemill::fleet {

class ChildProcess {
 public:
  // argv[0] is the program; `env` entries ("NAME=value") are added to ours.
  ChildProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env);
  ~ChildProcess();  // closes stdin, waits briefly, then SIGKILL; always reaps
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const noexcept { return pid_; }
  std::int64_t spawn_ns() const noexcept { return spawn_ns_; }
  int stdout_fd() const noexcept { return out_fd_; }
  void send(const std::string& line);  // one line to its stdin
  // Reads what is available (non-blocking); complete lines go to lines().
  // False once the child closed its stdout.
  bool pump();
  std::vector<std::string>& lines() noexcept { return lines_; }
  void close_stdin() noexcept;
  // Waits until it exits; SIGKILL after `grace`. Returns the exit status
  // (waitpid's), or -1 when it had to be killed.
  int finish(std::chrono::milliseconds grace) noexcept;

 private:
  pid_t pid_{-1};
  int in_fd_{-1};
  int out_fd_{-1};
  std::int64_t spawn_ns_{0};
  std::string buf_;
  std::vector<std::string> lines_;
};

struct ProcSample {
  bool ok{false};
  double cpu_s{0.0};     // utime + stime
  double rss_mib{0.0};   // VmRSS
  double pss_mib{-1.0};  // Pss from smaps_rollup (-1: not available)
  int threads{0};
};
ProcSample sample_proc(pid_t pid);

std::int64_t mono_ns();
std::string self_exe();

}  // namespace telemill::fleet
