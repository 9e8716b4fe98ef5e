#include "telemill/machine_site/app.hpp"

#include <algorithm>
#include <stdexcept>

#include "telemill/machine_site/sim_mill.hpp"

namespace telemill::machine_site {

std::unique_ptr<DriveBackend> make_backend(const std::string& name, const SimDriveConfig& drive, MonoTime start) {
  if (name == "sim") return std::make_unique<SimMillBackend>(drive, start);
  throw std::invalid_argument("unknown drive backend '" + name + "' (known: sim)");
}

MachineSiteApp::MachineSiteApp(const MachineProfile& profile, const CoreConfig& cfg,
                               std::unique_ptr<DriveBackend> backend, StatusSink& sink, Clock& clock)
    : backend_(std::move(backend)), clock_(clock) {
  if (!backend_) throw std::invalid_argument("machine site: no drive backend");
  core_ = std::make_unique<MachineCore>(profile, cfg, *backend_, sink);
  next_ = clock_.now();
}

void MachineSiteApp::cycle(MonoTime now) noexcept {
  if (hook_ != nullptr) hook_->before_cycle(now);
  core_->step(now);
  ++stats_.cycles;
  stats_.drive_failures = backend_->cycle_stats().failures;
  stats_.stall_catchups = core_->stall_resyncs();
}

void MachineSiteApp::step_to(MonoTime t) noexcept {
  const Nanos period = core_->servo_period();
  while (next_ <= t) {
    cycle(next_);
    next_ = next_ + period;
  }
}

void MachineSiteApp::next_deadline_after(MonoTime after) noexcept {
  const Nanos period = core_->servo_period();
  next_ = next_ + period;
  if (after - next_ > period) {
    // A whole period lost (the host stalled): skip the missed deadlines
    // instead of running a burst of cycles; the trajectory is a function
    // of time, so nothing is executed faster for it.
    ++stats_.overruns;
    const std::int64_t behind = (after - next_).count() / period.count();
    next_ = next_ + Nanos{behind * period.count()};
  }
}

void MachineSiteApp::step_late(MonoTime t) noexcept {
  if (t < next_) return step_to(t);
  stats_.max_late_ns = std::max(stats_.max_late_ns, (t - next_).count());
  cycle(t);
  next_deadline_after(t);
  while (next_ <= t) next_ = next_ + core_->servo_period();
}

void MachineSiteApp::run_loop(const std::atomic<bool>* stop, MonoTime end) noexcept {
  next_ = std::max(next_, clock_.now());
  while ((stop == nullptr || !stop->load(std::memory_order_acquire)) && next_ < end) {
    clock_.sleep_until(next_);
    const MonoTime start = clock_.now();
    const std::int64_t late = (start - next_).count();
    stats_.max_late_ns = std::max(stats_.max_late_ns, late);
    cycle(start);
    stats_.max_cycle_ns = std::max(stats_.max_cycle_ns, (clock_.now() - start).count());
    next_deadline_after(clock_.now());
  }
}

void MachineSiteApp::run_for(Nanos duration) noexcept {
  run_loop(nullptr, clock_.now() + duration);
}

void MachineSiteApp::run_until(const std::atomic<bool>& stop) noexcept {
  run_loop(&stop, MonoTime{INT64_MAX});
}

}  // namespace telemill::machine_site
