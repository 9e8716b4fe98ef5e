#include "telemill/link/fleet_station.hpp"

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>

#include "dds_support.hpp"
#include "telemill/link/convert.hpp"

namespace telemill::link {

using namespace detail;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// One machine's status, validated and counted; nothing else is kept.
class StatusTally final : public dds::DataReaderListener {
 public:
  explicit StatusTally(std::uint32_t machine_id) : machine_id_(machine_id) {}

  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    while (reader->take_next_sample(&wire_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      MachineStatus st;
      if (from_wire(wire_, machine_id_, st) != WireError::none) {
        refused.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      std::int64_t none = 0;
      first_ns.compare_exchange_strong(none, steady_ns(), std::memory_order_acq_rel);
      received.fetch_add(1, std::memory_order_relaxed);
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    matched.store(s.current_count, std::memory_order_release);
  }
  static dds::StatusMask mask() {
    dds::StatusMask m = dds::StatusMask::data_available();
    m << dds::StatusMask::subscription_matched();
    return m;
  }

  std::atomic<std::uint64_t> received{0};
  std::atomic<std::uint64_t> refused{0};
  std::atomic<std::int64_t> first_ns{0};
  std::atomic<int> matched{0};

 private:
  const std::uint32_t machine_id_;
  telemill_idl::MachineStatusWire wire_;  // only the reader's listener thread touches it
};

std::vector<std::uint32_t> checked_ids(const LinkOptions& o, const std::vector<std::uint32_t>& ids) {
  if (ids.empty()) throw std::invalid_argument("fleet station: no machine ids to connect to");
  std::vector<std::uint32_t> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end()) {
    throw std::invalid_argument("fleet station: machine id " + std::to_string(*dup) + " is listed twice");
  }
  if (o.secured()) {
    throw std::invalid_argument(
        "fleet station: security settings given, but the fleet station runs unsecured only (a secured one has "
        "not been tested)");
  }
  return ids;
}

}  // namespace

struct FleetStation::Impl {
  // Declared listeners and the partition's publisher and subscriber first,
  // entities last: the entities die first.
  struct Machine {
    Machine(std::uint32_t machine_id, const LinkOptions& o)
        : id(machine_id),
          tally(machine_id),
          monitor(
              machine_id, o.heartbeat_period, o.peer_lease, counters, [](bool, MonoTime) {}, /*single_peer=*/true) {}
    std::uint32_t id;
    LinkCounters counters;
    StatusTally tally;
    WriterWatch hb_watch;
    PeerMonitor monitor;
    PublisherPtr publisher;
    SubscriberPtr subscriber;
    WriterPtr hb_writer;
    ReaderPtr status_reader, ack_reader, hb_reader;
  };

  Impl(const LinkOptions& o, const std::vector<std::uint32_t>& ids)
      : session(o, o.participant_name.empty() ? "telemill-fleet-station" : o.participant_name, partitions(o, ids)) {
    status_type = session.register_type<GuardedStatusType>();
    ack_type = session.register_type<GuardedAckType>();
    hb_type = session.register_type<GuardedHeartbeatType>();
    status_topic = session.make_topic(kStatusTopic, status_type->getName());
    ack_topic = session.make_topic(kAckTopic, ack_type->getName());
    own_hb_topic = session.make_topic(kStationHeartbeatTopic, hb_type->getName());
    peer_hb_topic = session.make_topic(kMachineHeartbeatTopic, hb_type->getName());
    for (const std::uint32_t id : ids) {
      auto m = std::make_unique<Machine>(id, o);
      m->publisher = session.make_publisher(partition_name(id));
      m->subscriber = session.make_subscriber(partition_name(id));
      const auto lease = session.reader_lease("telemill_heartbeat_reader", m->subscriber.get());
      if (o.peer_lease > lease) {
        session.fail("peer_lease must not exceed the heartbeat readers' liveliness lease, the hard bound");
      }
      m->hb_writer = session.make_writer(*m->publisher, own_hb_topic.get(), "telemill_heartbeat_writer", &m->hb_watch,
                                         WriterWatch::mask());
      m->status_reader = session.make_reader(*m->subscriber, status_topic.get(), "telemill_status_reader", &m->tally,
                                             StatusTally::mask());
      // Matched so that the machine sees this station as MachineLink::wait_for_peer() expects; acks
      // answer commands, and this station sends none.
      m->ack_reader =
          session.make_reader(*m->subscriber, ack_topic.get(), "telemill_ack_reader", nullptr, dds::StatusMask::none());
      m->hb_reader = session.make_reader(*m->subscriber, peer_hb_topic.get(), "telemill_heartbeat_reader", &m->monitor,
                                         PeerMonitor::mask());
      m->monitor.set_max_lease(lease);
      m->monitor.attach(m->hb_writer.get());
      machines.push_back(std::move(m));
    }
    for (auto& m : machines) m->monitor.start();
  }

  ~Impl() {
    for (auto& m : machines) m->monitor.stop();
    session.stop_impairment();
    machines.clear();  // entities before the topics and the participant
  }

  static std::vector<std::string> partitions(const LinkOptions& o, const std::vector<std::uint32_t>& ids) {
    std::vector<std::string> names;
    for (const std::uint32_t id : checked_ids(o, ids)) names.push_back(partition_name(id));
    return names;
  }

  DomainSession session;
  GuardedStatusType* status_type{nullptr};
  GuardedAckType* ack_type{nullptr};
  GuardedHeartbeatType* hb_type{nullptr};
  TopicPtr status_topic, ack_topic, own_hb_topic, peer_hb_topic;
  std::vector<std::unique_ptr<Machine>> machines;
};

FleetStation::FleetStation(const LinkOptions& options, const std::vector<std::uint32_t>& machine_ids)
    : impl_(std::make_unique<Impl>(options, machine_ids)) {}

FleetStation::~FleetStation() = default;

std::size_t FleetStation::size() const noexcept {
  return impl_->machines.size();
}

FleetMachineView FleetStation::machine(std::size_t i) const noexcept {
  FleetMachineView v;
  if (i >= impl_->machines.size()) return v;
  const auto& m = *impl_->machines[i];
  v.machine_id = m.id;
  v.peer_alive = m.monitor.alive();
  v.status_writers_matched = m.tally.matched.load(std::memory_order_acquire);
  v.statuses_received = m.tally.received.load(std::memory_order_relaxed);
  v.statuses_refused = m.tally.refused.load(std::memory_order_relaxed);
  v.first_status_ns = m.tally.first_ns.load(std::memory_order_acquire);
  return v;
}

bool FleetStation::connected() const noexcept {
  for (std::size_t i = 0; i < impl_->machines.size(); ++i) {
    const FleetMachineView v = machine(i);
    if (!v.peer_alive || v.status_writers_matched < 1 || v.first_status_ns == 0) return false;
  }
  return true;
}

}  // namespace telemill::link
