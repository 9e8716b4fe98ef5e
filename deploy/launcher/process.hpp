#pragma once
// Child processes of the launcher: started with an argument vector, their
// output sent to a log file (and optionally passed through), stopped with a
// signal, reaped. No shell in between, so no quoting surprises.

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace telemill::demo {

class Child {
 public:
  // Throws std::runtime_error when the program cannot be started. stderr
  // goes to `log`, and stdout too; with `pass_stdout`, stdout is inherited
  // (a terminal stays one) and stderr goes both to `log` and to ours.
  Child(std::string name, std::vector<std::string> argv, const std::filesystem::path& log, bool pass_stdout = false);
  ~Child();  // kills (SIGKILL) and reaps a child still running
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  bool running();
  void signal(int sig);
  // Waits up to `timeout` for the child to exit; returns its exit code
  // (128 + signal when killed), or nullopt if it is still running.
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  // SIGTERM, then SIGKILL after `grace`; returns the exit code.
  int stop(std::chrono::milliseconds grace);
  std::optional<int> exit_code() const { return code_; }

 private:
  void finish_tee();

  std::string name_;
  pid_t pid_{-1};
  std::optional<int> code_;
  std::thread tee_;  // copies the child's stderr to its log and ours, until EOF
};

}  // namespace telemill::demo
