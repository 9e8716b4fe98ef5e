#include "process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace telemill::demo {

namespace {
void write_all(int fd, const char* p, ssize_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, static_cast<std::size_t>(n));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;  // a full disk or a closed terminal: the child must not block on it
    p += w;
    n -= w;
  }
}

int decode(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 255;
}
}  // namespace

Child::Child(std::string name, std::vector<std::string> argv, const std::filesystem::path& log, bool pass_stdout)
    : name_(std::move(name)) {
  if (argv.empty()) throw std::runtime_error(name_ + ": empty command");
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  int tee_fds[2] = {-1, -1};
  if (!log.empty() && pass_stdout) {
    if (::pipe2(tee_fds, O_CLOEXEC) != 0) {
      throw std::runtime_error(name_ + ": cannot make a pipe for its log: " + std::strerror(errno));
    }
    posix_spawn_file_actions_adddup2(&fa, tee_fds[1], STDERR_FILENO);
  } else if (!log.empty()) {
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, STDERR_FILENO, STDOUT_FILENO);
  }
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  const int rc = posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (tee_fds[1] >= 0) ::close(tee_fds[1]);
  if (rc != 0) {
    if (tee_fds[0] >= 0) ::close(tee_fds[0]);
    throw std::runtime_error(name_ + ": cannot start " + argv[0] + ": " + std::strerror(rc));
  }
  if (tee_fds[0] >= 0) {
    const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    tee_ = std::thread([in = tee_fds[0], log_fd] {
      char buf[4096];
      for (;;) {
        const ssize_t n = ::read(in, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        if (log_fd >= 0) write_all(log_fd, buf, n);
        write_all(STDERR_FILENO, buf, n);
      }
      ::close(in);
      if (log_fd >= 0) ::close(log_fd);
    });
  }
}

void Child::finish_tee() {
  // The child has exited, so its end of the pipe is closed: EOF follows
  // what it wrote, and the log is complete once this returns.
  if (tee_.joinable()) tee_.join();
}

Child::~Child() {
  if (pid_ > 0 && !code_) {
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  finish_tee();
}

bool Child::running() {
  return !wait_for(std::chrono::milliseconds(0)).has_value();
}

void Child::signal(int sig) {
  if (pid_ > 0 && !code_) ::kill(pid_, sig);
}

std::optional<int> Child::wait_for(std::chrono::milliseconds timeout) {
  if (code_) return code_;
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      code_ = decode(status);
      finish_tee();
      return code_;
    }
    if (r < 0 && errno != EINTR) {
      code_ = 255;
      return code_;
    }
    if (std::chrono::steady_clock::now() >= end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

int Child::stop(std::chrono::milliseconds grace) {
  if (code_) return *code_;
  signal(SIGTERM);
  if (auto c = wait_for(grace)) return *c;
  signal(SIGKILL);
  return wait_for(std::chrono::milliseconds(5000)).value_or(255);
}

}  // namespace telemill::demo
