#include "dds_support.hpp"

#include <fastdds/rtps/common/PortParameters.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <set>
#include <stdexcept>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TELEMILL_LINK_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define TELEMILL_LINK_ASAN 1
#endif

#ifdef TELEMILL_LINK_ASAN
// libfastrtps 2.9.1 deletes an object through a pointer of another size in
// RTPSReader's destructor (ASan: new-delete-type-mismatch, 64 vs 56 bytes,
// inside the uninstrumented library). Every process that deletes a DDS reader
// hits it, so the check is off for any binary linking this library; every
// other ASan check stays on, and ASAN_OPTIONS still override this default.
extern "C" const char* __asan_default_options() {
  return "new_delete_type_mismatch=0";
}
#endif

namespace telemill::link::detail {

using eprosima::fastrtps::types::ReturnCode_t;

std::string partition_name(std::uint32_t machine_id) {
  return "telemill/m" + std::to_string(machine_id);
}

std::int64_t steady_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

namespace {

std::mutex g_setup_mu;

// Intra-process delivery would hand samples between participants of one
// process without any transport, bypassing the impairment layer; it is off
// for the whole process before the first participant exists.
void prepare_library() {
  eprosima::fastrtps::LibrarySettingsAttributes att;
  att.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(att);
}

// The factory keeps profiles for the whole process; load each file once.
void load_profiles_once(const std::string& file) {
  static std::set<std::string> loaded;
  if (loaded.count(file) != 0) return;
  auto* factory = dds::DomainParticipantFactory::get_instance();
  // The factory loads FASTRTPS_DEFAULT_PROFILES_FILE by itself; loading it a
  // second time would fail on duplicate profile names.
  const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  if (env != nullptr && file == env) {
    if (factory->load_profiles() != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("link: cannot load the Fast DDS QoS profiles in '" + file +
                               "' (named by FASTRTPS_DEFAULT_PROFILES_FILE; missing file or invalid XML)");
    }
    loaded.insert(file);
    return;
  }
  if (factory->load_XML_profiles_file(file) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("link: cannot load the Fast DDS QoS profiles in '" + file +
                             "' (missing file or invalid XML; see the Fast DDS log above)");
  }
  loaded.insert(file);
}

// ---- discovery beyond one LAN ----
// Unicast peers, no multicast and a bind address on the participant QoS. A
// locator with a null address listens on every allowed interface, and a null
// port means the well-known port for this domain and participant id, so the
// ports stay those of docs/link.md ("Ports") and a firewall can name them.
void apply_discovery(const LinkOptions& o, dds::DomainParticipantQos& pqos,
                     eprosima::fastdds::rtps::UDPv4TransportDescriptor* udp) {
  using eprosima::fastrtps::rtps::IPLocator;
  using eprosima::fastrtps::rtps::Locator_t;
  auto& builtin = pqos.wire_protocol().builtin;
  if (udp != nullptr && !o.bind_address.empty()) udp->interfaceWhiteList.push_back(o.bind_address);
  for (const auto& text : o.peers) {
    const PeerLocator p = parse_peer(text, "link: peer");
    Locator_t loc(LOCATOR_KIND_UDPv4, p.port);
    IPLocator::setIPv4(loc, p.address[0], p.address[1], p.address[2], p.address[3]);
    builtin.initialPeersList.push_back(loc);
  }
  if (!o.multicast) {
    builtin.metatrafficMulticastLocatorList.clear();
    builtin.metatrafficUnicastLocatorList.clear();
    Locator_t any(LOCATOR_KIND_UDPv4, 0);
    builtin.metatrafficUnicastLocatorList.push_back(any);
    pqos.wire_protocol().default_multicast_locator_list.clear();
  } else if (!o.peers.empty()) {
    // Listed peers replace the multicast group as announcement targets; keep
    // it so that hosts on this LAN still find this one without a list.
    Locator_t group(LOCATOR_KIND_UDPv4,
                    eprosima::fastrtps::rtps::PortParameters{}.getMulticastPort(static_cast<uint32_t>(o.domain_id)));
    IPLocator::setIPv4(group, 239, 255, 0, 1);
    builtin.initialPeersList.push_back(group);
  }
}

}  // namespace

// ---- deleters ----
void ParticipantDeleter::operator()(dds::DomainParticipant* p) const noexcept {
  if (p == nullptr) return;
  p->set_listener(nullptr);
  p->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(p);
}
void PublisherDeleter::operator()(dds::Publisher* p) const noexcept {
  if (p != nullptr) owner->delete_publisher(p);
}
void SubscriberDeleter::operator()(dds::Subscriber* s) const noexcept {
  if (s != nullptr) owner->delete_subscriber(s);
}
void TopicDeleter::operator()(dds::Topic* t) const noexcept {
  if (t != nullptr) owner->delete_topic(t);
}
void WriterDeleter::operator()(dds::DataWriter* w) const noexcept {
  if (w == nullptr) return;
  w->set_listener(nullptr);
  owner->delete_datawriter(w);
}
void ReaderDeleter::operator()(dds::DataReader* r) const noexcept {
  if (r == nullptr) return;
  r->set_listener(nullptr);
  owner->delete_datareader(r);
}

void ParticipantLog::on_participant_discovery(dds::DomainParticipant*,
                                              eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) {
  using S = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
  const char* what = info.status == S::DISCOVERED_PARTICIPANT ? "discovered"
                     : info.status == S::REMOVED_PARTICIPANT  ? "removed"
                     : info.status == S::DROPPED_PARTICIPANT  ? "dropped (lease expired)"
                                                              : "changed";
  spdlog::debug("link {}: participant '{}' {}", name_, info.info.m_participantName.to_string(), what);
}

// ---- DomainSession ----

DomainSession::DomainSession(const LinkOptions& o, const std::string& default_name) {
  create(o, default_name, {partition_name(o.machine_id)});
  // One partition per machine id: endpoints of other machines on the same
  // domain never match, so neither data nor liveliness can cross over.
  dds::PublisherQos pubq = dds::PUBLISHER_QOS_DEFAULT;
  pubq.partition().push_back(partition_name(o.machine_id).c_str());
  publisher_ = PublisherPtr(participant_->create_publisher(pubq), PublisherDeleter{participant_.get()});
  if (!publisher_) fail("cannot create the publisher");
  subscriber_ = make_subscriber(partition_name(o.machine_id));
}

DomainSession::DomainSession(const LinkOptions& o, const std::string& default_name,
                             const std::vector<std::string>& partitions) {
  if (partitions.empty()) throw std::invalid_argument("link: an endpoint spanning machines needs a partition");
  create(o, default_name, partitions);
}

SubscriberPtr DomainSession::make_subscriber(const std::string& partition) {
  dds::SubscriberQos subq = dds::SUBSCRIBER_QOS_DEFAULT;
  subq.partition().push_back(partition.c_str());
  SubscriberPtr s(participant_->create_subscriber(subq), SubscriberDeleter{participant_.get()});
  if (!s) fail("cannot create the subscriber in partition " + partition);
  return s;
}

void DomainSession::create(const LinkOptions& o, const std::string& default_name,
                           const std::vector<std::string>& partitions) {
  o.validate();
  qos_file_ = resolve_qos_file(o);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos pqos;
  {
    std::lock_guard<std::mutex> lk(g_setup_mu);
    prepare_library();
    load_profiles_once(qos_file_);
    if (factory->get_participant_qos_from_profile(kParticipantProfile, pqos) != ReturnCode_t::RETCODE_OK) {
      fail(std::string("no participant profile '") + kParticipantProfile + "'");
    }
  }
  const std::string name = o.participant_name.empty() ? default_name : o.participant_name;
  pqos.name(name);

  // Transports are set here, not in XML: the impairment layer cannot be
  // described in 2.9.1's XML, and the built-in transports (UDP + SHM) would
  // bypass it. Exactly one transport is used.
  std::shared_ptr<eprosima::fastdds::rtps::TransportDescriptorInterface> low;
  if (o.transport == TransportKind::shm) {
    low = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
  } else {
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    apply_discovery(o, pqos, udp.get());
    low = udp;
  }
  pqos.transport().use_builtin_transports = false;
  pqos.transport().user_transports.clear();
  if (o.impairment_layer || o.impairment.active()) {
    impairment_ = std::make_shared<LinkImpairment>(o.impairment);
    pqos.transport().user_transports.push_back(std::make_shared<ImpairedTransportDescriptor>(low, impairment_));
  } else {
    pqos.transport().user_transports.push_back(low);
  }

  const bool secured = apply_security(o, partitions, pqos);

  participant_log_ = std::make_unique<ParticipantLog>(name);
  participant_ = ParticipantPtr(factory->create_participant(static_cast<dds::DomainId_t>(o.domain_id), pqos,
                                                            participant_log_.get(), dds::StatusMask::none()));
  if (!participant_) {
    fail("cannot create the DDS participant on domain " + std::to_string(o.domain_id) +
         (secured ? ": " + secured_creation_hint(security_files_) : std::string()));
  }
}

// ---- security ----
bool DomainSession::apply_security(const LinkOptions& o, const std::vector<std::string>& partitions,
                                   dds::DomainParticipantQos& pqos) {
  if (!o.secured()) return false;
  partition_.clear();
  for (const auto& p : partitions) partition_ += (partition_.empty() ? "" : ", ") + p;
  security_files_ = resolve_security_files(o.security);
  check_security_files(security_files_, o.domain_id, partitions);
  for (const auto& [key, value] : security_properties(security_files_)) {
    pqos.properties().properties().emplace_back(key, value);
  }
  return true;
}

std::string DomainSession::permission_hint(const char* action, const std::string& topic) const {
  if (security_files_.permissions.empty()) return {};
  return std::string(", or the permissions ") + security_files_.permissions + " grant no right to " + action + " " +
         topic + " in " + partition_ + ": is this identity of the right role (pki list)?";
}

DomainSession::~DomainSession() {
  stop_impairment();
}

void DomainSession::stop_impairment() noexcept {
  if (impairment_) impairment_->stop();
}

Origin DomainSession::origin() const noexcept {
  Origin o;
  const auto& prefix = participant_->guid().guidPrefix;
  for (std::size_t i = 0; i < 12; ++i) o.guid[i] = prefix.value[i];
  return o;
}

void DomainSession::fail(const std::string& what) const {
  throw std::runtime_error("link: " + what + " (QoS file '" + qos_file_ + "')");
}

TopicPtr DomainSession::make_topic(const char* topic_name, const char* type_name) {
  dds::Topic* topic = participant_->create_topic(topic_name, type_name, dds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) fail(std::string("cannot create topic ") + topic_name + permission_hint("use", topic_name));
  return TopicPtr(topic, TopicDeleter{participant_.get()});
}

WriterPtr DomainSession::make_writer(dds::Topic* topic, const char* profile, dds::DataWriterListener* listener,
                                     const dds::StatusMask& mask) {
  if (!publisher_) fail("this endpoint spans machines and publishes nothing");
  dds::DataWriterQos q;
  if (publisher_->get_datawriter_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK) {
    fail(std::string("no data_writer profile '") + profile + "'");
  }
  dds::DataWriter* w = publisher_->create_datawriter(topic, q, listener, mask);
  if (w == nullptr) {
    fail(std::string("cannot create the writer of profile '") + profile + "' (inconsistent QoS?" +
         permission_hint("publish", topic->get_name()) + ")");
  }
  return WriterPtr(w, WriterDeleter{publisher_.get()});
}

ReaderPtr DomainSession::make_reader(dds::Topic* topic, const char* profile, dds::DataReaderListener* listener,
                                     const dds::StatusMask& mask) {
  if (!subscriber_) fail("this endpoint spans machines: make a reader in one of its subscribers");
  return make_reader(*subscriber_, topic, profile, listener, mask);
}

ReaderPtr DomainSession::make_reader(dds::Subscriber& subscriber, dds::Topic* topic, const char* profile,
                                     dds::DataReaderListener* listener, const dds::StatusMask& mask) {
  dds::DataReaderQos q;
  if (subscriber.get_datareader_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK) {
    fail(std::string("no data_reader profile '") + profile + "'");
  }
  dds::DataReader* r = subscriber.create_datareader(topic, q, listener, mask);
  if (r == nullptr) {
    fail(std::string("cannot create the reader of profile '") + profile + "' (inconsistent QoS?" +
         permission_hint("subscribe", topic->get_name()) + ")");
  }
  return ReaderPtr(r, ReaderDeleter{&subscriber});
}

PublisherPtr DomainSession::make_publisher(const std::string& partition) {
  dds::PublisherQos pubq = dds::PUBLISHER_QOS_DEFAULT;
  pubq.partition().push_back(partition.c_str());
  PublisherPtr p(participant_->create_publisher(pubq), PublisherDeleter{participant_.get()});
  if (!p) fail("cannot create the publisher in partition " + partition);
  return p;
}

WriterPtr DomainSession::make_writer(dds::Publisher& publisher, dds::Topic* topic, const char* profile,
                                     dds::DataWriterListener* listener, const dds::StatusMask& mask) {
  dds::DataWriterQos q;
  if (publisher.get_datawriter_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK) {
    fail(std::string("no data_writer profile '") + profile + "'");
  }
  dds::DataWriter* w = publisher.create_datawriter(topic, q, listener, mask);
  if (w == nullptr) {
    fail(std::string("cannot create the writer of profile '") + profile + "' (inconsistent QoS?" +
         permission_hint("publish", topic->get_name()) + ")");
  }
  return WriterPtr(w, WriterDeleter{&publisher});
}

std::chrono::nanoseconds DomainSession::reader_lease(const char* profile, dds::Subscriber* subscriber) const {
  dds::Subscriber* s = subscriber != nullptr ? subscriber : subscriber_.get();
  if (s == nullptr) fail(std::string("no subscriber to read the profile '") + profile + "' from");
  dds::DataReaderQos q;
  if (s->get_datareader_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK) {
    fail(std::string("no data_reader profile '") + profile + "'");
  }
  const auto& d = q.liveliness().lease_duration;
  return std::chrono::seconds(d.seconds) + std::chrono::nanoseconds(d.nanosec);
}

void EndpointTopics::create(DomainSession& session, const LinkOptions& o, const char* own_hb_topic,
                            const char* peer_hb_topic) {
  const auto lease = session.reader_lease("telemill_heartbeat_reader");
  if (o.peer_lease > lease) {
    session.fail("peer_lease must not exceed the heartbeat readers' liveliness lease, the hard bound");
  }
  setpoint_type = session.register_type<GuardedSetpointBatchType>();
  status_type = session.register_type<GuardedStatusType>();
  command_type = session.register_type<GuardedCommandType>();
  ack_type = session.register_type<GuardedAckType>();
  hb_type = session.register_type<GuardedHeartbeatType>();
  setpoint = session.make_topic(kSetpointTopic, setpoint_type->getName());
  status = session.make_topic(kStatusTopic, status_type->getName());
  command = session.make_topic(kCommandTopic, command_type->getName());
  ack = session.make_topic(kAckTopic, ack_type->getName());
  own_hb = session.make_topic(own_hb_topic, hb_type->getName());
  peer_hb = session.make_topic(peer_hb_topic, hb_type->getName());
}

std::uint64_t EndpointTopics::payloads_refused() const noexcept {
  return setpoint_type->refused() + status_type->refused() + command_type->refused() + ack_type->refused() +
         hb_type->refused();
}

bool wait_for_peer(const PeerMonitor& monitor, const WriterWatch& a, const WriterWatch& b,
                   std::chrono::nanoseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  if (!monitor.wait_alive(timeout)) return false;
  while (a.matched() == 0 || b.matched() == 0) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

void set_partitioned(const DomainSession& session, bool on) noexcept {
  if (auto* imp = session.impairment()) imp->set_partitioned(on);
}

ImpairmentStats impairment_stats(const DomainSession& session) {
  auto* imp = session.impairment();
  return imp != nullptr ? imp->stats() : ImpairmentStats{};
}

}  // namespace telemill::link::detail
