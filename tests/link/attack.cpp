#include "attack.hpp"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include <array>
#include <atomic>
#include <chrono>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <thread>
#include <vector>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"
#include "telemill/link/security.hpp"

namespace telemill::link::test {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// Counts only remote endpoints and samples: with side "all" the attacker's
// own readers and writers of one topic match each other.
struct Counter final : dds::DataWriterListener, dds::DataReaderListener {
  bool remote(const dds::InstanceHandle_t& h) const {
    for (std::size_t i = 0; i < 12; ++i) {  // the GUID prefix: the participant
      if (own.value[i] != h.value[i]) return true;
    }
    return false;
  }
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& s) override {
    if (s.current_count_change > 0 && remote(s.last_subscription_handle)) writer_matched.fetch_add(1);
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    if (s.current_count_change > 0 && remote(s.last_publication_handle)) reader_matched.fetch_add(1);
  }
  void on_data_available(dds::DataReader* r) override {
    dds::SampleInfo info;
    while (r->take_next_sample(buffer, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data && remote(info.publication_handle)) read.fetch_add(1);
    }
  }
  void* buffer{nullptr};
  dds::InstanceHandle_t own;
  std::atomic<int> writer_matched{0}, reader_matched{0};
  std::atomic<std::uint64_t> read{0};
};

struct TopicSpec {
  const char* name;
  const char* writer_profile;
  const char* reader_profile;
  std::size_t type;  // 0 setpoints, 1 status, 2 command, 3 ack, 4 heartbeat
  bool station_writes;
};

constexpr std::array<TopicSpec, 6> kTopics{{
    {"telemill/setpoints", "telemill_setpoint_writer", "telemill_setpoint_reader", 0, true},
    {"telemill/status", "telemill_status_writer", "telemill_status_reader", 1, false},
    {"telemill/commands", "telemill_command_writer", "telemill_command_reader", 2, true},
    {"telemill/acks", "telemill_ack_writer", "telemill_ack_reader", 3, false},
    {"telemill/heartbeat/station", "telemill_heartbeat_writer", "telemill_heartbeat_reader", 4, true},
    {"telemill/heartbeat/machine", "telemill_heartbeat_writer", "telemill_heartbeat_reader", 4, false},
}};

}  // namespace

std::string to_string(const AttackReport& r) {
  return "ATTACK participant=" + std::to_string(r.participant ? 1 : 0) + " topics=" + std::to_string(r.topics) +
         " writers=" + std::to_string(r.writers) + " readers=" + std::to_string(r.readers) +
         " writer_matches=" + std::to_string(r.writer_matches) + " reader_matches=" + std::to_string(r.reader_matches) +
         " written=" + std::to_string(r.written) + " read=" + std::to_string(r.read);
}

AttackReport run_attack(const LinkOptions& o, const std::string& side, bool skip_crl, double duration_s) {
  AttackReport rep;
  auto* factory = dds::DomainParticipantFactory::get_instance();
  factory->load_XML_profiles_file(default_qos_file());
  dds::DomainParticipantQos pq;
  factory->get_participant_qos_from_profile("telemill_participant", pq);
  pq.name("attacker");
  pq.transport().use_builtin_transports = false;
  pq.transport().user_transports.clear();
  pq.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
  // Credentials go straight to the plugins: an attacker runs no checks of ours.
  if (o.security.requested()) {
    SecurityFiles files = resolve_security_files(o.security);
    if (skip_crl) files.crl.clear();
    for (const auto& [k, v] : security_properties(files)) {
      pq.properties().properties().emplace_back(k, v);
    }
  }
  dds::DomainParticipant* p =
      factory->create_participant(static_cast<dds::DomainId_t>(o.domain_id), pq, nullptr, dds::StatusMask::none());
  if (p == nullptr) return rep;
  rep.participant = true;

  std::array<dds::TypeSupport, 5> types{
      dds::TypeSupport(new GuardedSetpointBatchType()), dds::TypeSupport(new GuardedStatusType()),
      dds::TypeSupport(new GuardedCommandType()), dds::TypeSupport(new GuardedAckType()),
      dds::TypeSupport(new GuardedHeartbeatType())};
  for (auto& t : types) t.register_type(p);

  const std::string partition = "telemill/m" + std::to_string(o.machine_id);
  dds::PublisherQos pubq;
  pubq.partition().push_back(partition.c_str());
  dds::SubscriberQos subq;
  subq.partition().push_back(partition.c_str());
  dds::Publisher* pub = p->create_publisher(pubq);
  dds::Subscriber* sub = p->create_subscriber(subq);

  telemill_idl::SetpointBatch batch_buf;
  telemill_idl::MachineStatusWire status_buf;
  telemill_idl::CommandWire command_buf;
  telemill_idl::CommandAckWire ack_buf;
  telemill_idl::Heartbeat hb_buf;
  std::array<void*, 5> buffers{&batch_buf, &status_buf, &command_buf, &ack_buf, &hb_buf};

  std::array<Counter, kTopics.size()> counters;
  std::array<dds::DataWriter*, kTopics.size()> writers{};
  std::array<dds::DataReader*, kTopics.size()> readers{};
  for (std::size_t i = 0; i < kTopics.size(); ++i) {
    const TopicSpec& t = kTopics[i];
    dds::Topic* topic = p->create_topic(t.name, types[t.type].get_type_name(), dds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) continue;
    ++rep.topics;
    counters[i].buffer = buffers[t.type];
    counters[i].own = p->get_instance_handle();
    const bool write = side == "all" || (side == "station") == t.station_writes;
    const bool read = side == "all" || (side == "station") != t.station_writes;
    dds::DataWriterQos wq;
    if (write && pub != nullptr &&
        pub->get_datawriter_qos_from_profile(t.writer_profile, wq) == ReturnCode_t::RETCODE_OK) {
      writers[i] = pub->create_datawriter(topic, wq, &counters[i], dds::StatusMask::publication_matched());
      if (writers[i] != nullptr) ++rep.writers;
    }
    dds::DataReaderQos rq;
    if (read && sub != nullptr &&
        sub->get_datareader_qos_from_profile(t.reader_profile, rq) == ReturnCode_t::RETCODE_OK) {
      dds::StatusMask m = dds::StatusMask::subscription_matched();
      m << dds::StatusMask::data_available();
      readers[i] = sub->create_datareader(topic, rq, &counters[i], m);
      if (readers[i] != nullptr) ++rep.readers;
    }
  }

  // Well-formed samples a station or a machine would write. The setpoint
  // stream starts where a homed machine stands, as a real one must.
  const std::uint32_t mid = o.machine_id;
  const auto start = std::chrono::steady_clock::now();
  std::uint64_t n = 0;
  while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(duration_s)) {
    const auto now_ns = std::chrono::steady_clock::now().time_since_epoch().count();
    for (std::size_t i = 0; i < kTopics.size(); ++i) {
      if (writers[i] == nullptr) continue;
      bool ok = false;
      switch (kTopics[i].type) {
        case 0: {
          // Eight new setpoints per sample (1.25 ms apart), so whatever got
          // through would outnumber a 1 kHz stream's own.
          batch_buf.machine_id(mid);
          batch_buf.session_id(666);
          batch_buf.count(8);
          for (std::uint64_t k = 0; k < 8; ++k) {
            Setpoint sp;
            sp.machine_id = mid;
            sp.session_id = 666;
            sp.sequence = 8 * n + k;
            sp.period_ns = 1'250'000;
            sp.source_time_ns = now_ns;
            sp.p_M = MachinePoint(0.001 * static_cast<double>(sp.sequence), 0.0, 0.0);
            to_wire(sp, now_ns, batch_buf.history()[k]);
          }
          ok = writers[i]->write(&batch_buf);
          break;
        }
        case 1: {
          MachineStatus st;
          st.machine_id = mid;
          st.state = MachineState::running;
          to_wire(st, status_buf);
          ok = writers[i]->write(&status_buf);
          break;
        }
        case 2: {
          Command c;
          c.machine_id = mid;
          c.command_id = 900 + n;
          c.type = n % 2 == 0 ? CommandType::enable : CommandType::home;
          to_wire(c, command_buf);
          ok = writers[i]->write(&command_buf);
          break;
        }
        case 3: {
          CommandAck a;
          a.machine_id = mid;
          a.command_id = 1;
          a.accepted = true;
          to_wire(a, ack_buf);
          ok = writers[i]->write(&ack_buf);
          break;
        }
        default: {
          hb_buf.machine_id(mid);
          hb_buf.incarnation(0xbadc0ffee);
          hb_buf.counter(n);
          hb_buf.sent_time_ns(now_ns);
          ok = writers[i]->write(&hb_buf);
          break;
        }
      }
      if (ok) ++rep.written;
    }
    ++n;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (auto& c : counters) {
    rep.writer_matches += c.writer_matched.load();
    rep.reader_matches += c.reader_matched.load();
    rep.read += c.read.load();
  }
  p->delete_contained_entities();
  factory->delete_participant(p);
  return rep;
}

}  // namespace telemill::link::test
