#pragma once
// Child processes for the link tests: spawn the peer helper, read its stdout
// line by line with a timeout, kill it.

#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

extern char** environ;

namespace telemill::link::test {

class Child {
 public:
  explicit Child(const std::vector<std::string>& args) {
    int fds[2];
    if (pipe(fds) != 0) return;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
    posix_spawn_file_actions_addclose(&fa, fds[0]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    close(fds[1]);
    fd_ = fds[0];
  }
  ~Child() {
    kill_now(SIGKILL);
    if (fd_ >= 0) close(fd_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool started() const { return pid_ > 0; }

  // Waits for a line that starts with `prefix`; returns it (empty on timeout or EOF).
  std::string wait_line(const std::string& prefix, std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      for (auto pos = buf_.find('\n'); pos != std::string::npos; pos = buf_.find('\n')) {
        std::string line = buf_.substr(0, pos);
        buf_.erase(0, pos + 1);
        lines_.push_back(line);
        if (line.rfind(prefix, 0) == 0) return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      if (left.count() <= 0) return {};
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char tmp[512];
      const ssize_t n = read(fd_, tmp, sizeof tmp);
      if (n <= 0) return {};
      buf_.append(tmp, static_cast<std::size_t>(n));
    }
  }

  void kill_now(int sig) {
    if (pid_ > 0) {
      ::kill(pid_, sig);
      int st = 0;
      waitpid(pid_, &st, 0);
      pid_ = -1;
    }
  }
  // Waits for a normal exit; returns the exit code (or -1).
  int wait_exit(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0 && std::chrono::steady_clock::now() < until) {
      int st = 0;
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      }
      // keep draining the pipe so the child never blocks on a full pipe
      (void)wait_line("\x01never", std::chrono::milliseconds(20));
    }
    return -1;
  }
  const std::vector<std::string>& lines() const { return lines_; }

 private:
  pid_t pid_{-1};
  int fd_{-1};
  std::string buf_;
  std::vector<std::string> lines_;
};

}  // namespace telemill::link::test
