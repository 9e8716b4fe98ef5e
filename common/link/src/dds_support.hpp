#pragma once
// DDS plumbing shared by both endpoints (private to telemill_link):
// RAII owners for every entity, profile loading, participant QoS with our
// transports, and the heartbeat/peer-liveness machinery.

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "telemill/core/clock.hpp"
#include "telemill/link/guarded_types.hpp"
#include "telemill/link/impaired_transport.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/link_quality.hpp"
#include "telemill/link/link_stats.hpp"

namespace telemill::link::detail {

namespace dds = eprosima::fastdds::dds;

// Topic names and profile names (deploy/qos/telemill_link.xml).
inline constexpr const char* kSetpointTopic = "telemill/setpoints";
inline constexpr const char* kStatusTopic = "telemill/status";
inline constexpr const char* kCommandTopic = "telemill/commands";
inline constexpr const char* kAckTopic = "telemill/acks";
inline constexpr const char* kStationHeartbeatTopic = "telemill/heartbeat/station";
inline constexpr const char* kMachineHeartbeatTopic = "telemill/heartbeat/machine";
inline constexpr const char* kParticipantProfile = "telemill_participant";

std::string partition_name(std::uint32_t machine_id);
std::int64_t steady_ns() noexcept;

// ---- RAII owners. Each deleter detaches the listener first, so no callback
// can reach a listener after its entity is gone; members of an endpoint are
// declared so that entities die before their listeners and before the
// participant that contains them.
struct ParticipantDeleter {
  void operator()(dds::DomainParticipant* p) const noexcept;
};
struct PublisherDeleter {
  dds::DomainParticipant* owner;
  void operator()(dds::Publisher* p) const noexcept;
};
struct SubscriberDeleter {
  dds::DomainParticipant* owner;
  void operator()(dds::Subscriber* s) const noexcept;
};
struct TopicDeleter {
  dds::DomainParticipant* owner;
  void operator()(dds::Topic* t) const noexcept;
};
struct WriterDeleter {
  dds::Publisher* owner;
  void operator()(dds::DataWriter* w) const noexcept;
};
struct ReaderDeleter {
  dds::Subscriber* owner;
  void operator()(dds::DataReader* r) const noexcept;
};
using ParticipantPtr = std::unique_ptr<dds::DomainParticipant, ParticipantDeleter>;
using PublisherPtr = std::unique_ptr<dds::Publisher, PublisherDeleter>;
using SubscriberPtr = std::unique_ptr<dds::Subscriber, SubscriberDeleter>;
using TopicPtr = std::unique_ptr<dds::Topic, TopicDeleter>;
using WriterPtr = std::unique_ptr<dds::DataWriter, WriterDeleter>;
using ReaderPtr = std::unique_ptr<dds::DataReader, ReaderDeleter>;

// Discovery is only logged; the mask is none() so that this listener never
// takes DATA_ON_READERS away from the readers' own on_data_available.
class ParticipantLog final : public dds::DomainParticipantListener {
 public:
  explicit ParticipantLog(std::string name) : name_(std::move(name)) {}
  void on_participant_discovery(dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;

 private:
  std::string name_;
};

// Every writer gets one of these (2.9.1 dereferences a null writer listener
// when an offered deadline is missed).
class WriterWatch final : public dds::DataWriterListener {
 public:
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& s) override {
    matched_.store(s.current_count, std::memory_order_release);
  }
  void on_offered_deadline_missed(dds::DataWriter*, const dds::OfferedDeadlineMissedStatus&) override {
    deadline_missed_.fetch_add(1, std::memory_order_relaxed);
  }
  void on_liveliness_lost(dds::DataWriter*, const dds::LivelinessLostStatus&) override {
    liveliness_lost_.fetch_add(1, std::memory_order_relaxed);
  }
  int matched() const noexcept { return matched_.load(std::memory_order_acquire); }
  static dds::StatusMask mask() {
    dds::StatusMask m = dds::StatusMask::publication_matched();
    m << dds::StatusMask::offered_deadline_missed() << dds::StatusMask::liveliness_lost();
    return m;
  }

 private:
  std::atomic<int> matched_{0};
  std::atomic<std::uint64_t> deadline_missed_{0};
  std::atomic<std::uint64_t> liveliness_lost_{0};
};

// The participant, its publisher and subscriber, the impairment layer and the
// loaded profiles of one endpoint.
class DomainSession {
 public:
  // An endpoint of one machine: its publisher and subscriber are in the
  // partition telemill/m<machine id>.
  DomainSession(const LinkOptions& o, const std::string& default_name);
  // An endpoint that reads several machines: no publisher or subscriber of
  // its own (make_subscriber() one per partition), and the credentials are
  // checked against `partitions` instead of the machine id's.
  DomainSession(const LinkOptions& o, const std::string& default_name, const std::vector<std::string>& partitions);
  ~DomainSession();
  DomainSession(const DomainSession&) = delete;
  DomainSession& operator=(const DomainSession&) = delete;

  // Registers a guarded type once; the session keeps it alive.
  template <class G>
  G* register_type() {
    auto* t = new G();
    dds::TypeSupport ts(t);
    if (ts.register_type(participant_.get()) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      fail(std::string("cannot register type ") + ts.get_type_name());
    }
    types_.push_back(ts);
    return t;
  }
  TopicPtr make_topic(const char* topic_name, const char* type_name);
  WriterPtr make_writer(dds::Topic* topic, const char* profile, dds::DataWriterListener* listener,
                        const dds::StatusMask& mask);
  ReaderPtr make_reader(dds::Topic* topic, const char* profile, dds::DataReaderListener* listener,
                        const dds::StatusMask& mask);
  // A subscriber in one partition, and a reader in it (spanning endpoints).
  SubscriberPtr make_subscriber(const std::string& partition);
  ReaderPtr make_reader(dds::Subscriber& subscriber, dds::Topic* topic, const char* profile,
                        dds::DataReaderListener* listener, const dds::StatusMask& mask);
  // A publisher in one partition, and a writer in it: a spanning endpoint
  // that writes to each machine (the fleet station's heartbeats) keeps one
  // per machine, so a machine site matches, and receives, only its own.
  PublisherPtr make_publisher(const std::string& partition);
  WriterPtr make_writer(dds::Publisher& publisher, dds::Topic* topic, const char* profile,
                        dds::DataWriterListener* listener, const dds::StatusMask& mask);
  // Liveliness lease of a reader profile (for validating the heartbeat
  // period), from the session's subscriber or, spanning, from `subscriber`.
  std::chrono::nanoseconds reader_lease(const char* profile, dds::Subscriber* subscriber = nullptr) const;

  // Joins the impairment worker; call before any entity is deleted.
  void stop_impairment() noexcept;
  LinkImpairment* impairment() const noexcept { return impairment_.get(); }
  // This participant as the peer sees it in a sample's writer GUID (entity id zero).
  Origin origin() const noexcept;
  const std::string& qos_file() const { return qos_file_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  void create(const LinkOptions& o, const std::string& default_name, const std::vector<std::string>& partitions);
  std::string qos_file_;
  // ---- security ----
  // Checks the credentials against the partitions (naming any problem) and
  // sets the plugin properties; false when the link runs unsecured.
  bool apply_security(const LinkOptions& o, const std::vector<std::string>& partitions,
                      dds::DomainParticipantQos& pqos);
  // What to add to an entity-creation error when the link is secured.
  std::string permission_hint(const char* action, const std::string& topic) const;
  SecurityFiles security_files_;
  std::string partition_;
  std::shared_ptr<LinkImpairment> impairment_;
  std::unique_ptr<ParticipantLog> participant_log_;
  // Declared after what they use, so they are destroyed first.
  ParticipantPtr participant_;
  PublisherPtr publisher_;
  SubscriberPtr subscriber_;
  std::vector<dds::TypeSupport> types_;
};

// Writes this side's heartbeat at a fixed period from its own thread, and
// watches the other side's heartbeat writers, each on its own: a writer is
// alive while its MANUAL_BY_TOPIC liveliness holds (the QoS profile's lease,
// the hard bound) and its heartbeats are not stale by the link's own measure
// (a LinkQualityEstimator per writer). The peer side is alive while any of
// its writers is. A writer lost is reported to `lost` with its participant
// (a machine site with several stations needs to know which one went); with
// `single_peer` (a station: one machine per id) a writer lost while another
// lives means the peer restarted, and is reported as a loss followed by
// alive, so a restart is never silent. The link's quality (the worst of the
// live writers) goes to `quality` about once a second, from the heartbeat
// thread.
class PeerMonitor final : public dds::DataReaderListener {
 public:
  using Report = std::function<void(bool alive, MonoTime at)>;
  using QualityReport = std::function<void(const LinkQuality&)>;
  using LostReport = std::function<void(const Origin& participant, MonoTime at)>;

  PeerMonitor(std::uint32_t machine_id, std::chrono::nanoseconds period, std::chrono::nanoseconds min_lease,
              LinkCounters& counters, Report report, bool single_peer, QualityReport quality = {},
              LostReport lost = {});
  // The hard bound (the heartbeat reader's DDS lease); before start().
  void set_max_lease(std::chrono::nanoseconds lease) noexcept;
  LinkQuality quality() const;
  ~PeerMonitor() override;

  // Wiring (after construction, before start()).
  void attach(dds::DataWriter* own_heartbeat_writer) { writer_ = own_heartbeat_writer; }
  void start();
  void stop() noexcept;  // joins the heartbeat thread; idempotent

  bool alive() const noexcept { return alive_.load(std::memory_order_acquire); }
  bool wait_alive(std::chrono::nanoseconds timeout) const;
  // The heartbeat ping so far (not for a real-time loop: it sorts a copy).
  RoundTripStats round_trip() const;
  // Median of the newest kRecentRoundTrips echoes, 0 before the first; no
  // allocation (the machine's publisher thread puts it in each status).
  std::int64_t recent_round_trip_ns() const noexcept;
  static constexpr std::size_t kRecentRoundTrips = 16;

  void on_data_available(dds::DataReader* reader) override;
  void on_liveliness_changed(dds::DataReader* reader, const dds::LivelinessChangedStatus& s) override;
  void on_requested_deadline_missed(dds::DataReader*, const dds::RequestedDeadlineMissedStatus&) override {
    LinkCounters::inc(counters_.heartbeat_deadline_missed);
  }
  static dds::StatusMask mask() {
    dds::StatusMask m = dds::StatusMask::data_available();
    m << dds::StatusMask::liveliness_changed() << dds::StatusMask::requested_deadline_missed();
    return m;
  }

 private:
  // One heartbeat writer of the other side (all under mu_).
  struct PeerWriter {
    bool used{false};
    bool alive{false};
    Origin writer{};
    std::uint64_t incarnation{0};
    std::int64_t last_rx_ns{0};
    LinkQualityEstimator estimator{0, 0};
  };
  static constexpr std::size_t kMaxPeerWriters = 8;

  void run();
  void set_alive(bool alive);  // under mu_
  PeerWriter& writer_slot(const Origin& w) noexcept;
  void lose(PeerWriter& p, std::int64_t now_ns);  // under mu_
  void update_alive();                            // under mu_

  const std::uint32_t machine_id_;
  const std::chrono::nanoseconds period_;
  const std::uint64_t incarnation_;
  LinkCounters& counters_;
  Report report_;
  const bool single_peer_;
  QualityReport quality_report_;
  LostReport lost_report_;
  const std::int64_t min_lease_ns_;
  std::int64_t max_lease_ns_;
  dds::DataWriter* writer_{nullptr};

  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  bool stop_{false};
  int alive_writers_{0};
  std::array<PeerWriter, kMaxPeerWriters> peers_{};
  // The heartbeat ping (under mu_): the peer's last send stamp and when it
  // arrived, and a window of measured round trips.
  std::int64_t peer_sent_ns_{0};
  std::int64_t peer_rx_ns_{0};
  static constexpr std::size_t kRoundTrips = 8192;
  std::vector<std::int64_t> round_trips_ns_ = std::vector<std::int64_t>(kRoundTrips);
  std::uint64_t round_trip_count_{0};
  std::atomic<bool> alive_{false};
  std::thread thread_;
};

// The five guarded types and six topics of an endpoint, the heartbeat topics
// named from its own side. Declare it after the DomainSession and before the
// writers and readers, so it dies after them and before the participant.
struct EndpointTopics {
  GuardedSetpointBatchType* setpoint_type{nullptr};
  GuardedStatusType* status_type{nullptr};
  GuardedCommandType* command_type{nullptr};
  GuardedAckType* ack_type{nullptr};
  GuardedHeartbeatType* hb_type{nullptr};
  TopicPtr setpoint, status, command, ack, own_hb, peer_hb;

  // Also checks the heartbeat period against the profile's liveliness lease.
  void create(DomainSession& session, const LinkOptions& o, const char* own_hb_topic, const char* peer_hb_topic);
  // Payloads the guarded types refused to decode, all topics together.
  std::uint64_t payloads_refused() const noexcept;
};

// The parts of the endpoint API that do not depend on the side.
bool wait_for_peer(const PeerMonitor& monitor, const WriterWatch& a, const WriterWatch& b,
                   std::chrono::nanoseconds timeout);
void set_partitioned(const DomainSession& session, bool on) noexcept;
ImpairmentStats impairment_stats(const DomainSession& session);

}  // namespace telemill::link::detail
