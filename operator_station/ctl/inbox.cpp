#include "inbox.hpp"

namespace telemill::ctl {

void CtlInbox::on_status(const MachineStatus& st, MonoTime) noexcept {
  {
    std::lock_guard<std::mutex> lk(mu_);
    status_.status = st;
    ++status_.number;
  }
  cv_.notify_all();
}

void CtlInbox::on_ack(const CommandAck& ack, MonoTime rx_time) noexcept {
  {
    std::lock_guard<std::mutex> lk(mu_);
    // A tool run sends two commands at most; others' acks are few too, but
    // keep the list bounded all the same.
    if (acks_.size() >= 256) acks_.erase(acks_.begin());
    try {
      acks_.push_back(Ack{ack, rx_time});
    } catch (...) {
      return;
    }
  }
  cv_.notify_all();
}

std::optional<CtlInbox::Status> CtlInbox::wait_status(std::uint64_t after,
                                                      std::chrono::steady_clock::time_point until) const {
  std::unique_lock<std::mutex> lk(mu_);
  if (!cv_.wait_until(lk, until, [&] { return status_.number > after; })) return std::nullopt;
  return status_;
}

std::optional<CtlInbox::Status> CtlInbox::latest_status() const {
  std::lock_guard<std::mutex> lk(mu_);
  if (status_.number == 0) return std::nullopt;
  return status_;
}

std::optional<CtlInbox::Ack> CtlInbox::wait_ack(std::uint64_t command_id,
                                                std::chrono::steady_clock::time_point until) const {
  std::unique_lock<std::mutex> lk(mu_);
  std::optional<Ack> found;
  cv_.wait_until(lk, until, [&] {
    for (const Ack& a : acks_) {
      if (a.ack.command_id == command_id) {
        found = a;
        return true;
      }
    }
    return false;
  });
  return found;
}

}  // namespace telemill::ctl
