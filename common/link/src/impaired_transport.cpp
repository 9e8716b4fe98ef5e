#include "telemill/link/impaired_transport.hpp"

#include <fastdds/rtps/network/SenderResource.h>
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>

#include <chrono>

namespace telemill::link {

namespace {
std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

LinkImpairment::LinkImpairment(const ImpairmentConfig& cfg) : cfg_(cfg), model_(cfg, MonoTime{steady_ns()}) {
  worker_ = std::thread([this] { run(); });
}

LinkImpairment::~LinkImpairment() {
  stop();
}

void LinkImpairment::stop() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (stopping_ && !worker_.joinable()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable() && worker_.get_id() != std::this_thread::get_id()) worker_.join();
  std::lock_guard<std::mutex> lk(mu_);
  while (!queue_.empty()) {
    queue_.pop();
    ++stats_.dropped_after_stop;
  }
}

ImpairmentStats LinkImpairment::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stats_;
}

void LinkImpairment::on_receive(eprosima::fastdds::rtps::TransportReceiverInterface* next,
                                const eprosima::fastrtps::rtps::octet* data, std::uint32_t size,
                                const eprosima::fastrtps::rtps::Locator_t& local,
                                const eprosima::fastrtps::rtps::Locator_t& remote) {
  const std::int64_t now = steady_ns();
  bool deliver_now = false;
  bool wake_worker = false;
  {
    std::lock_guard<std::mutex> lk(mu_);
    ++stats_.packets_in;
    if (stopping_) {
      ++stats_.dropped_after_stop;
      return;
    }
    // The model sees every packet, partitioned or not, so a partition does not
    // shift the random stream of the packets after it.
    const PacketFate fate = model_.next(MonoTime{now});
    if (partitioned()) {
      ++stats_.dropped_partition;
      return;
    }
    if (fate.drop) {
      switch (fate.why) {
        case PacketFate::Why::burst: ++stats_.dropped_burst; break;
        case PacketFate::Why::stall: ++stats_.dropped_stall; break;
        default: ++stats_.dropped_random; break;
      }
      return;
    }
    if (fate.reordered) ++stats_.reordered;
    if (fate.due.ns <= now && queue_.empty()) {
      // Nothing waits ahead of it: hand it on in this receive thread (keeps a
      // clean link as fast as no layer at all).
      ++stats_.delivered;
      deliver_now = true;
    } else if (queue_.size() >= cfg_.max_queued_packets) {
      ++stats_.dropped_overflow;
      return;
    } else {
      // Wake the worker only when this packet is now the earliest: otherwise it
      // is already sleeping until an earlier due time and would wake for nothing.
      wake_worker = queue_.empty() || fate.due.ns < queue_.top().due_ns;
      queue_.push(Packet{fate.due.ns, order_++, next, local, remote,
                         std::vector<eprosima::fastrtps::rtps::octet>(data, data + size)});
      if (queue_.size() > stats_.max_queued) stats_.max_queued = queue_.size();
    }
  }
  if (deliver_now) {
    next->OnDataReceived(data, size, local, remote);
  } else if (wake_worker) {
    cv_.notify_one();
  }
}

void LinkImpairment::run() {
  // The default 50 us timer slack would add itself to every injected delay.
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  // The worker stands in for the wire: if the system allows it, it runs at the
  // lowest real-time priority so that a busy host does not add its scheduling
  // delay to every injected delay. It does little work per packet. Without the
  // permission it stays at normal priority (and says so once).
  if (cfg_.realtime_worker) {
    sched_param sp{};
    sp.sched_priority = 1;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
      spdlog::info(
          "link impairment: no real-time priority for the delivery worker; "
          "injected delays may run late on a busy host");
    }
  }
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    if (stopping_) return;
    if (queue_.empty()) {
      cv_.wait(lk);
      continue;
    }
    const std::int64_t due = queue_.top().due_ns;
    const std::int64_t now = steady_ns();
    if (due > now) {
      cv_.wait_until(lk, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(due)));
      continue;
    }
    // top() is const; moving out is safe because pop() follows at once and
    // the ordering fields (due_ns, order) are left intact by the move.
    Packet p = std::move(const_cast<Packet&>(queue_.top()));
    queue_.pop();
    ++stats_.delivered;
    const std::int64_t late = steady_ns() - p.due_ns;
    if (late > 100'000) ++stats_.late_over_100us;
    if (late > 1'000'000) ++stats_.late_over_1ms;
    if (late > stats_.max_late_ns) stats_.max_late_ns = late;
    lk.unlock();
    p.next->OnDataReceived(p.bytes.data(), static_cast<std::uint32_t>(p.bytes.size()), p.local, p.remote);
    lk.lock();
  }
}

eprosima::fastdds::rtps::TransportInterface* ImpairedTransportDescriptor::create_transport() const {
  return new ImpairedTransport(*this);
}

bool ImpairedTransport::send(eprosima::fastrtps::rtps::SenderResource* low_sender_resource,
                             const eprosima::fastrtps::rtps::octet* send_buffer, std::uint32_t send_buffer_size,
                             eprosima::fastrtps::rtps::LocatorsIterator* destination_locators_begin,
                             eprosima::fastrtps::rtps::LocatorsIterator* destination_locators_end,
                             const std::chrono::steady_clock::time_point& timeout) {
  // Impairment is applied on receipt (each process impairs what reaches it),
  // so sending passes straight through.
  return low_sender_resource->send(send_buffer, send_buffer_size, destination_locators_begin, destination_locators_end,
                                   timeout);
}

void ImpairedTransport::receive(eprosima::fastdds::rtps::TransportReceiverInterface* next_receiver,
                                const eprosima::fastrtps::rtps::octet* receive_buffer,
                                std::uint32_t receive_buffer_size,
                                const eprosima::fastrtps::rtps::Locator_t& local_locator,
                                const eprosima::fastrtps::rtps::Locator_t& remote_locator) {
  descriptor_.impairment->on_receive(next_receiver, receive_buffer, receive_buffer_size, local_locator, remote_locator);
}

}  // namespace telemill::link
