#include "telemill/operator_station/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace telemill {

std::string lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    return std::string("mlockall failed (") + std::strerror(errno) +
           "): pages may fault in the loops; raise RLIMIT_MEMLOCK or grant CAP_IPC_LOCK";
  }
  return {};
}

std::string make_thread_realtime(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    return std::string("SCHED_FIFO priority ") + std::to_string(priority) + " refused (" + std::strerror(rc) +
           "): running at normal priority, expect more jitter; grant CAP_SYS_NICE or an rtprio limit";
  }
  return {};
}

PeriodicThread::PeriodicThread(std::string name, Clock& clock, double rate_hz, int rt_priority, Body body,
                               bool catch_up, std::function<void()> prepare)
    : name_(std::move(name)),
      clock_(clock),
      rate_hz_(rate_hz),
      rt_priority_(rt_priority),
      body_(std::move(body)),
      catch_up_(catch_up),
      prepare_(std::move(prepare)) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    throw std::invalid_argument("periodic thread '" + name_ + "': bad rate " + std::to_string(rate_hz));
  }
}

PeriodicThread::~PeriodicThread() {
  stop();
}

void PeriodicThread::start() {
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
}

void PeriodicThread::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

std::string PeriodicThread::rt_warning() const {
  return rt_done_.load(std::memory_order_acquire) ? rt_warning_ : std::string{};
}

void PeriodicThread::run() {
  if (rt_priority_ > 0) rt_warning_ = make_thread_realtime(rt_priority_);
  rt_done_.store(true, std::memory_order_release);
  if (prepare_) prepare_();
  const double period_ns_f = 1e9 / rate_hz_;
  const auto period_ns = static_cast<std::int64_t>(std::llround(period_ns_f));
  const MonoTime start = clock_.now() + Nanos{period_ns};
  std::int64_t k = 0;
  MonoTime prev_wake = start;
  while (!stop_.load(std::memory_order_acquire)) {
    const MonoTime deadline =
        start + Nanos{static_cast<std::int64_t>(std::llround(static_cast<double>(k) * period_ns_f))};
    clock_.sleep_until(deadline);
    const MonoTime wake = clock_.now();
    const std::int64_t late = (wake - deadline).count();
    const std::int64_t actual_period = k == 0 ? period_ns : (wake - prev_wake).count();
    prev_wake = wake;
    const std::int64_t body_ns = body_(deadline, late, actual_period);
    timing_.wake_late.add(late);
    if (k > 0) timing_.period_err.add(std::llabs(actual_period - period_ns));
    timing_.body.add(body_ns);
    ++timing_.iterations;
    ++k;
    // A whole period late: count it and skip to the next future deadline
    // rather than running a burst of back-to-back iterations.
    const MonoTime after = clock_.now();
    const MonoTime next = start + Nanos{static_cast<std::int64_t>(std::llround(static_cast<double>(k) * period_ns_f))};
    if (!catch_up_ && after - next >= Nanos{period_ns}) {
      const auto skip = static_cast<std::int64_t>(static_cast<double>((after - start).count()) / period_ns_f) + 1;
      timing_.overruns += static_cast<std::uint64_t>(skip - k);
      k = skip;
    } else if (late >= period_ns) {
      ++timing_.overruns;
    }
  }
}

}  // namespace telemill
