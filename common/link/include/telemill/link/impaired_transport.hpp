#pragma once
// The link-impairment layer at the transport: a Fast DDS ChainingTransport
// that hands every received datagram to a LinkImpairment, which drops it or
// delivers a copy later from its own worker thread. Because it sits under
// RTPS, discovery, heartbeats, acknowledgements and data all see the same
// impaired link (docs/link.md, "Impairment").
//
// Lifetime: the LinkImpairment is shared by the descriptor, the transport
// and the endpoint that owns the participant. The endpoint calls stop()
// before it deletes the participant: stop() joins the worker and discards the
// queue, so no delivery ever reaches a receiver the participant freed.

#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <queue>
#include <thread>
#include <vector>

#include "telemill/link/impairment.hpp"

namespace telemill::link {

class LinkImpairment {
 public:
  // Validates the configuration (throws std::invalid_argument naming the bad field).
  explicit LinkImpairment(const ImpairmentConfig& cfg);
  ~LinkImpairment();
  LinkImpairment(const LinkImpairment&) = delete;
  LinkImpairment& operator=(const LinkImpairment&) = delete;

  // Stops and joins the worker and discards queued packets; later packets are
  // dropped. Idempotent.
  void stop();

  // A partition switch: while on, every packet in either direction of this
  // process's receive path is dropped (the peer and this side both go silent).
  void set_partitioned(bool on) noexcept { partitioned_.store(on, std::memory_order_release); }
  bool partitioned() const noexcept { return partitioned_.load(std::memory_order_acquire); }

  ImpairmentStats stats() const;
  const ImpairmentConfig& config() const { return cfg_; }

  // Called by ImpairedTransport on the transport's receive threads.
  void on_receive(eprosima::fastdds::rtps::TransportReceiverInterface* next,
                  const eprosima::fastrtps::rtps::octet* data, std::uint32_t size,
                  const eprosima::fastrtps::rtps::Locator_t& local, const eprosima::fastrtps::rtps::Locator_t& remote);

 private:
  struct Packet {
    std::int64_t due_ns;
    std::uint64_t order;  // arrival order breaks ties, so equal due times stay FIFO
    eprosima::fastdds::rtps::TransportReceiverInterface* next;
    eprosima::fastrtps::rtps::Locator_t local;
    eprosima::fastrtps::rtps::Locator_t remote;
    std::vector<eprosima::fastrtps::rtps::octet> bytes;
  };
  struct Later {
    bool operator()(const Packet& a, const Packet& b) const {
      return a.due_ns != b.due_ns ? a.due_ns > b.due_ns : a.order > b.order;
    }
  };
  void run();

  const ImpairmentConfig cfg_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  ImpairmentModel model_;                                          // guarded by mu_
  std::priority_queue<Packet, std::vector<Packet>, Later> queue_;  // guarded by mu_
  std::uint64_t order_{0};
  ImpairmentStats stats_;  // guarded by mu_
  bool stopping_{false};
  std::atomic<bool> partitioned_{false};
  std::thread worker_;
};

// The descriptor Fast DDS copies and asks for a transport.
struct ImpairedTransportDescriptor : public eprosima::fastdds::rtps::ChainingTransportDescriptor {
  ImpairedTransportDescriptor(std::shared_ptr<eprosima::fastdds::rtps::TransportDescriptorInterface> low,
                              std::shared_ptr<LinkImpairment> imp)
      : ChainingTransportDescriptor(std::move(low)), impairment(std::move(imp)) {}
  eprosima::fastdds::rtps::TransportInterface* create_transport() const override;

  std::shared_ptr<LinkImpairment> impairment;
};

class ImpairedTransport final : public eprosima::fastdds::rtps::ChainingTransport {
 public:
  explicit ImpairedTransport(const ImpairedTransportDescriptor& d) : ChainingTransport(d), descriptor_(d) {}

  // Must return this transport's own descriptor: a null here crashes
  // participant creation in 2.9.1 (NetworkFactory::RegisterTransport).
  eprosima::fastdds::rtps::TransportDescriptorInterface* get_configuration() override { return &descriptor_; }

  bool send(eprosima::fastrtps::rtps::SenderResource* low_sender_resource,
            const eprosima::fastrtps::rtps::octet* send_buffer, std::uint32_t send_buffer_size,
            eprosima::fastrtps::rtps::LocatorsIterator* destination_locators_begin,
            eprosima::fastrtps::rtps::LocatorsIterator* destination_locators_end,
            const std::chrono::steady_clock::time_point& timeout) override;

  void receive(eprosima::fastdds::rtps::TransportReceiverInterface* next_receiver,
               const eprosima::fastrtps::rtps::octet* receive_buffer, std::uint32_t receive_buffer_size,
               const eprosima::fastrtps::rtps::Locator_t& local_locator,
               const eprosima::fastrtps::rtps::Locator_t& remote_locator) override;

 private:
  ImpairedTransportDescriptor descriptor_;
};

}  // namespace telemill::link
