#include "telemill/machine_site/drive.hpp"

#include <time.h>

#include <algorithm>

namespace telemill::machine_site {
namespace {

// Wall-clock cost of a call, for the cycle statistics only: it never feeds
// back into behaviour, so lock-step runs stay deterministic.
std::int64_t cpu_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

Status DriveBackend::checked(MonoTime now) noexcept {
  if (now.ns < last_now_ns_) return Status::bad_period;  // time ran backwards
  last_now_ns_ = now.ns;
  return Status::ok;
}

Status DriveBackend::read(MonoTime now, DriveFeedback& out) noexcept {
  Status s = checked(now);
  const std::int64_t t0 = cpu_now_ns();
  if (s == Status::ok) s = do_read(now, out);
  stats_.last_read_ns = cpu_now_ns() - t0;
  stats_.max_read_ns = std::max(stats_.max_read_ns, stats_.last_read_ns);
  ++stats_.reads;
  if (s != Status::ok) ++stats_.failures;
  return s;
}

Status DriveBackend::write(MonoTime now, const DriveTargets& targets) noexcept {
  Status s = checked(now);
  const std::int64_t t0 = cpu_now_ns();
  if (s == Status::ok && targets.t_ns < now.ns) s = Status::bad_period;
  if (s == Status::ok) s = do_write(now, targets);
  stats_.last_write_ns = cpu_now_ns() - t0;
  stats_.max_write_ns = std::max(stats_.max_write_ns, stats_.last_write_ns);
  ++stats_.writes;
  if (s != Status::ok) ++stats_.failures;
  return s;
}

Status DriveBackend::enable(bool on, MonoTime now) noexcept {
  const Status s = do_enable(on, now);
  if (s != Status::ok) ++stats_.failures;
  return s;
}

Status DriveBackend::home(const std::array<double, 3>& motor_mm, MonoTime now) noexcept {
  const Status s = do_home(motor_mm, now);
  if (s != Status::ok) ++stats_.failures;
  return s;
}

Status DriveBackend::stop_output(MonoTime now) noexcept {
  const Status s = do_stop_output(now);
  if (s != Status::ok) ++stats_.failures;
  return s;
}

}  // namespace telemill::machine_site
