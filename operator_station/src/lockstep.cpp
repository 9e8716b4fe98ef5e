#include "telemill/operator_station/lockstep.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace telemill {

MonoTime LockstepScheduler::deadline(const Entry& e, std::int64_t k) {
  const double offset_ns = std::round(static_cast<double>(k) * 1e9 / e.rate_hz);
  return e.first + Nanos{static_cast<std::int64_t>(offset_ns)};
}

void LockstepScheduler::add(std::string name, double rate_hz, MonoTime first, Task task) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0 || rate_hz > 1e6) {
    throw std::invalid_argument("lock-step task '" + name + "': rate " + std::to_string(rate_hz) +
                                " Hz must be in (0, 1e6]");
  }
  if (!task) throw std::invalid_argument("lock-step task '" + name + "': empty function");
  Entry e{std::move(name), rate_hz, first, 0, first, std::move(task)};
  tasks_.push_back(std::move(e));
}

MonoTime LockstepScheduler::next_deadline() const {
  MonoTime best{std::numeric_limits<std::int64_t>::max()};
  for (const auto& e : tasks_) best = std::min(best, e.due);
  return best;
}

void LockstepScheduler::run_until(MonoTime t_end) {
  while (true) {
    Entry* next = nullptr;
    for (auto& e : tasks_) {
      if (e.due <= t_end && (next == nullptr || e.due < next->due)) next = &e;  // ties: first added
    }
    if (next == nullptr) break;
    if (next->due > clock_.now()) clock_.set(next->due);
    const MonoTime due = next->due;
    next->task(due);
    ++next->k;
    next->due = deadline(*next, next->k);
  }
  if (t_end > clock_.now()) clock_.set(t_end);
}

}  // namespace telemill
