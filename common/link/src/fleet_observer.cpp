#include "telemill/link/fleet_observer.hpp"

#include <charconv>
#include <map>
#include <mutex>
#include <stdexcept>

#include "dds_support.hpp"
#include "telemill/link/convert.hpp"
#include "telemill/link/security.hpp"

namespace telemill::link {

using namespace detail;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

constexpr const char* kWildcard = "telemill/*";

// "telemill/m12" -> 12; 0 for anything else (a pattern such as telemill/*).
std::uint32_t machine_of(const std::string& partition) {
  const std::string prefix = "telemill/m";
  if (partition.rfind(prefix, 0) != 0 || partition.size() == prefix.size()) return 0;
  std::uint32_t id = 0;
  const char* b = partition.data() + prefix.size();
  const char* e = partition.data() + partition.size();
  const auto r = std::from_chars(b, e, id);
  return r.ec == std::errc() && r.ptr == e ? id : 0;
}

// One per partition: knows which machine id its samples must carry.
class StatusListener final : public dds::DataReaderListener {
 public:
  using Sink = std::function<void(const MachineStatus&)>;
  StatusListener(std::uint32_t machine_id, Sink sink, std::atomic<std::uint64_t>& refused)
      : machine_id_(machine_id), sink_(std::move(sink)), refused_(refused) {}

  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    while (reader->take_next_sample(&wire_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      MachineStatus st;
      // A pattern partition cannot vouch for an id: the sample's own is taken.
      const std::uint32_t expected = machine_id_ != 0 ? machine_id_ : wire_.machine_id();
      if (from_wire(wire_, expected, st) != WireError::none) {
        refused_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      sink_(st);
    }
  }
  static dds::StatusMask mask() { return dds::StatusMask::data_available(); }

 private:
  const std::uint32_t machine_id_;
  Sink sink_;
  std::atomic<std::uint64_t>& refused_;
  telemill_idl::MachineStatusWire wire_;  // only touched on this reader's listener thread
};

}  // namespace

std::vector<std::string> fleet_partitions(const LinkOptions& o) {
  if (!o.secured()) return {kWildcard};
  const SecurityFiles files = resolve_security_files(o.security);
  // Every file and signature first, so that a missing identity is named as
  // such; the partitions are then the grant's own.
  check_security_files(files, o.domain_id, std::vector<std::string>{});
  std::vector<std::string> parts = granted_subscribe_partitions(files, o.domain_id);
  if (parts.empty()) {
    throw std::runtime_error("link security: the permissions of identity '" + o.security.identity +
                             "' grant no partition to subscribe to on domain " + std::to_string(o.domain_id));
  }
  return parts;
}

struct FleetObserver::Impl {
  Impl(const LinkOptions& o, std::vector<std::string> parts)
      : partitions(parts.empty() ? fleet_partitions(o) : std::move(parts)),
        session(o, o.participant_name.empty() ? "telemill-observer" : o.participant_name, partitions) {
    status_type = session.register_type<GuardedStatusType>();
    status_topic = session.make_topic(kStatusTopic, status_type->getName());
    for (const auto& p : partitions) {
      listeners.push_back(std::make_unique<StatusListener>(
          machine_of(p), [this](const MachineStatus& st) { note(st); }, refused));
    }
    for (std::size_t i = 0; i < partitions.size(); ++i) {
      subscribers.push_back(session.make_subscriber(partitions[i]));
      readers.push_back(session.make_reader(*subscribers.back(), status_topic.get(), "telemill_status_reader",
                                            listeners[i].get(), StatusListener::mask()));
    }
  }

  void note(const MachineStatus& st) {
    std::lock_guard<std::mutex> lk(mu);
    FleetMachine& m = fleet[st.machine_id];
    m.status = st;
    m.received_ns = steady_ns();
    ++m.statuses;
  }

  std::vector<std::string> partitions;
  std::atomic<std::uint64_t> refused{0};
  mutable std::mutex mu;
  std::map<std::uint32_t, FleetMachine> fleet;  // under mu
  // Listeners before the session: they outlive every entity. Then the
  // topic, the subscribers and last their readers, so that each dies before
  // what contains it.
  std::vector<std::unique_ptr<StatusListener>> listeners;
  DomainSession session;
  GuardedStatusType* status_type{nullptr};
  TopicPtr status_topic;
  std::vector<SubscriberPtr> subscribers;
  std::vector<ReaderPtr> readers;
};

FleetObserver::FleetObserver(const LinkOptions& options, std::vector<std::string> partitions)
    : impl_(std::make_unique<Impl>(options, std::move(partitions))) {}

FleetObserver::~FleetObserver() = default;

std::vector<FleetMachine> FleetObserver::machines() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  std::vector<FleetMachine> out;
  out.reserve(impl_->fleet.size());
  for (const auto& [id, m] : impl_->fleet) out.push_back(m);
  return out;
}

const std::vector<std::string>& FleetObserver::partitions() const noexcept {
  return impl_->partitions;
}

std::uint64_t FleetObserver::refused() const noexcept {
  return impl_->refused.load(std::memory_order_relaxed);
}

std::uint64_t FleetObserver::controller_id() const noexcept {
  return telemill::controller_id(impl_->session.origin());
}

}  // namespace telemill::link
