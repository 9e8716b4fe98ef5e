// The link between real processes: this test process hosts one endpoint and
// spawns the other (telemill_link_peer). Every test uses its own DDS domain
// (110..129) so that ctest can run them in parallel.

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"
#include "telemill/link/machine_link.hpp"
#include "telemill/link/station_link.hpp"
#include "test_support.hpp"

using namespace telemill;
using namespace telemill::link;
using namespace std::chrono_literals;
using telemill::link::test::Child;

namespace {

std::unique_ptr<Child> spawn_peer(const std::string& role, int domain, std::vector<std::string> extra = {}) {
  // The unsecured library default on this side, so the peer is told --insecure.
  std::vector<std::string> args{TELEMILL_LINK_PEER, "--role", role, "--domain", std::to_string(domain), "--insecure"};
  args.insert(args.end(), extra.begin(), extra.end());
  return std::make_unique<Child>(args);
}

LinkOptions options(int domain, std::uint32_t machine_id = 1) {
  LinkOptions o;
  o.domain_id = domain;
  o.machine_id = machine_id;
  return o;
}

bool valid(const Setpoint& sp) {
  return sp.p_M.all_finite() && std::isfinite(sp.spindle_rpm) && sp.spindle_rpm >= 0 && sp.period_ns > 0;
}

// Records everything, checks the inbox contract as it goes.
class RecordingMachineInbox final : public MachineInbox {
 public:
  void on_setpoint(const Setpoint& sp, MonoTime) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    if (!valid(sp)) ++invalid;
    setpoints.push_back(sp);
    cv.notify_all();
  }
  void on_command(const Command& c, MonoTime) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    commands.push_back(c);
    cv.notify_all();
  }
  void on_peer_alive(bool alive, MonoTime at) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    alive_events.emplace_back(alive, at);
    cv.notify_all();
  }
  template <class Pred>
  bool wait(std::chrono::milliseconds t, Pred p) {
    std::unique_lock<std::mutex> lk(mu);
    return cv.wait_for(lk, t, p);
  }
  std::mutex mu;
  std::condition_variable cv;
  std::vector<Setpoint> setpoints;
  std::vector<Command> commands;
  std::vector<std::pair<bool, MonoTime>> alive_events;
  int invalid{0};
};

class RecordingStationInbox final : public StationInbox {
 public:
  void on_status(const MachineStatus& st, MonoTime) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    last_status = st;
    ++statuses;
    if (st.machine_id != expected_machine) ++foreign;
    cv.notify_all();
  }
  void on_ack(const CommandAck& a, MonoTime) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    acks.push_back(a);
    cv.notify_all();
  }
  void on_peer_alive(bool alive, MonoTime at) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    alive_events.emplace_back(alive, at);
    cv.notify_all();
  }
  template <class Pred>
  bool wait(std::chrono::milliseconds t, Pred p) {
    std::unique_lock<std::mutex> lk(mu);
    return cv.wait_for(lk, t, p);
  }
  std::uint32_t expected_machine{1};
  std::mutex mu;
  std::condition_variable cv;
  MachineStatus last_status{};
  int statuses{0};
  int foreign{0};
  std::vector<CommandAck> acks;
  std::vector<std::pair<bool, MonoTime>> alive_events;
};

void stream(StationLink& link, std::uint32_t machine_id, std::uint64_t session, std::uint64_t count) {
  Setpoint sp;
  sp.machine_id = machine_id;
  sp.session_id = session;
  sp.period_ns = 1'000'000;
  auto next = std::chrono::steady_clock::now();
  for (std::uint64_t i = 0; i < count; ++i) {
    sp.sequence = i;
    sp.p_M = MachinePoint(0.001 * static_cast<double>(i), 0, 0);
    link.send_setpoint(sp);
    next += 1ms;
    std::this_thread::sleep_until(next);
  }
}

void expect_in_order(const std::vector<Setpoint>& v, std::uint64_t count, std::uint64_t session) {
  ASSERT_EQ(v.size(), count);
  for (std::uint64_t i = 0; i < count; ++i) {
    ASSERT_EQ(v[i].sequence, i);
    ASSERT_EQ(v[i].session_id, session);
  }
}

}  // namespace

TEST(LinkProcesses, StationDrivesMachineProcess) {
  RecordingStationInbox inbox;
  StationLink link(options(110), inbox);
  auto machine = spawn_peer("machine", 110);
  ASSERT_TRUE(machine->started());
  ASSERT_TRUE(link.wait_for_peer(20s)) << "machine site never became alive";
  std::this_thread::sleep_for(300ms);
  stream(link, 1, 5, 2000);
  Command c;
  c.machine_id = 1;
  c.command_id = 5;
  c.type = CommandType::enable;
  link.send_command(c);
  EXPECT_TRUE(inbox.wait(5s, [&] { return inbox.last_status.counters.received == 2000; }))
      << "machine saw " << inbox.last_status.counters.received;
  EXPECT_TRUE(inbox.wait(5s, [&] { return inbox.last_status.counters.executed == 1; }))
      << "the machine site never got the command";
  EXPECT_TRUE(inbox.wait(5s, [&] { return !inbox.acks.empty(); }));
  std::lock_guard<std::mutex> lk(inbox.mu);
  EXPECT_EQ(inbox.last_status.counters.rejected_total, 0u) << "order violations at the machine";
  EXPECT_EQ(inbox.last_status.last_sequence, 1999u);
  EXPECT_EQ(inbox.last_status.table_p_M, MachinePoint(1.0, 2.0, 3.0));
  ASSERT_FALSE(inbox.acks.empty());
  EXPECT_EQ(inbox.acks.back().command_id, 5u);
  EXPECT_TRUE(inbox.acks.back().accepted);
  EXPECT_EQ(link.stats().commands_unmatched, 0u);
}

namespace {
void machine_receives(int domain, const std::string& transport) {
  RecordingMachineInbox inbox;
  LinkOptions o = options(domain);
  o.transport = parse_transport(transport);
  MachineLink link(o, inbox);
  auto station =
      spawn_peer("station", domain, {"--transport", transport, "--count", "3000", "--rate", "1000", "--session", "42"});
  ASSERT_TRUE(station->started());
  ASSERT_EQ(station->wait_exit(30s), 0);
  EXPECT_TRUE(inbox.wait(2s, [&] { return !inbox.commands.empty(); }));
  std::lock_guard<std::mutex> lk(inbox.mu);
  expect_in_order(inbox.setpoints, 3000, 42);
  EXPECT_EQ(inbox.invalid, 0);
  ASSERT_EQ(inbox.commands.size(), 1u);
  EXPECT_EQ(inbox.commands[0].command_id, 77u);
  EXPECT_EQ(inbox.commands[0].type, CommandType::feed_hold);
  EXPECT_EQ(link.stats().setpoints_missing, 0u);
}
}  // namespace

TEST(LinkProcesses, MachineReceivesStreamOverUdp) {
  machine_receives(111, "udp");
}
TEST(LinkProcesses, MachineReceivesStreamOverShm) {
  machine_receives(112, "shm");
}

// ---- discovery beyond one LAN ----
// Both ends with multicast off find each other through a unicast peer alone
// (here the loopback address; the namespace tests in tests/integration do it
// between hosts), and each measures the heartbeat round trip on its own clock.
TEST(LinkProcesses, UnicastPeersWithoutMulticast) {
  RecordingMachineInbox inbox;
  LinkOptions o = options(127);
  o.peers = {"127.0.0.1"};
  o.multicast = false;
  MachineLink link(o, inbox);
  auto station = spawn_peer(
      "station", 127, {"--peer", "127.0.0.1", "--no-multicast", "--count", "2000", "--rate", "1000", "--session", "8"});
  ASSERT_TRUE(station->started());
  ASSERT_EQ(station->wait_exit(30s), 0);
  EXPECT_TRUE(inbox.wait(2s, [&] { return !inbox.commands.empty(); }));
  {
    std::lock_guard<std::mutex> lk(inbox.mu);
    expect_in_order(inbox.setpoints, 2000, 8);
    EXPECT_EQ(inbox.invalid, 0);
  }
  const RoundTripStats rt = link.round_trip();
  EXPECT_GT(rt.count, 0u) << "no heartbeat echo came back";
  EXPECT_GE(rt.min_ms, 0.0);
  EXPECT_LE(rt.min_ms, rt.p50_ms);
  EXPECT_LE(rt.p50_ms, rt.max_ms);
}

namespace {
// The machine's receive path loses 10% of packets in bursts of exactly 7.
LinkStats lossy_run(int domain, std::uint32_t history, RecordingMachineInbox& inbox) {
  LinkOptions o = options(domain);
  o.impairment = parse_impairment_spec("loss=10%,burst=7,burst_model=fixed,seed=4");
  MachineLink link(o, inbox);
  auto station = spawn_peer(
      "station", domain, {"--count", "3000", "--rate", "1000", "--session", "9", "--history", std::to_string(history)});
  EXPECT_EQ(station->wait_exit(40s), 0);
  const LinkStats s = link.stats();
  const ImpairmentStats is = link.impairment_stats();
  EXPECT_GT(is.dropped_burst, 100u);
  return s;
}
}  // namespace

TEST(LinkRedundancyProcesses, RecoversBurstsShorterThanHistory) {
  RecordingMachineInbox inbox;
  // Bursts of 7 are separated by one delivered datagram, but the impaired
  // path carries RTPS heartbeats, acknowledgements and discovery too: when
  // that one datagram is not a setpoint sample, the stream loses 14 in a row
  // (seen once, under ASan, with a history of 8: 7 missing). A history of 16
  // covers two merged bursts.
  const LinkStats s = lossy_run(113, 16, inbox);
  EXPECT_EQ(s.setpoints_missing, 0u);
  EXPECT_GT(s.setpoints_recovered, 100u);
  std::lock_guard<std::mutex> lk(inbox.mu);
  // The last burst may swallow the stream's final samples (nothing after them
  // to carry them); everything before is delivered in order.
  ASSERT_GE(inbox.setpoints.size(), 3000u - 7u);
  for (std::size_t i = 0; i < inbox.setpoints.size(); ++i) ASSERT_EQ(inbox.setpoints[i].sequence, i);
}

TEST(LinkRedundancyProcesses, LongerBurstsThanHistoryLoseSetpoints) {
  RecordingMachineInbox inbox;
  const LinkStats s = lossy_run(114, 4, inbox);
  EXPECT_GT(s.setpoints_missing, 0u);
  std::lock_guard<std::mutex> lk(inbox.mu);
  for (std::size_t i = 1; i < inbox.setpoints.size(); ++i) {
    ASSERT_GT(inbox.setpoints[i].sequence, inbox.setpoints[i - 1].sequence);  // still in order
  }
}

TEST(LinkProcesses, TwoMachinesShareADomainWithoutCrosstalk) {
  auto m1 = spawn_peer("machine", 115, {"--machine-id", "1"});
  auto m2 = spawn_peer("machine", 115, {"--machine-id", "2"});
  RecordingStationInbox in1, in2;
  in1.expected_machine = 1;
  in2.expected_machine = 2;
  StationLink s1(options(115, 1), in1);
  StationLink s2(options(115, 2), in2);
  ASSERT_TRUE(s1.wait_for_peer(20s));
  ASSERT_TRUE(s2.wait_for_peer(20s));
  std::this_thread::sleep_for(300ms);
  std::thread t1([&] { stream(s1, 1, 1, 500); });
  std::thread t2([&] { stream(s2, 2, 1, 300); });
  t1.join();
  t2.join();
  EXPECT_TRUE(in1.wait(5s, [&] { return in1.last_status.counters.received == 500; }));
  EXPECT_TRUE(in2.wait(5s, [&] { return in2.last_status.counters.received == 300; }));
  std::this_thread::sleep_for(200ms);  // any crosstalk would show up by now
  std::lock_guard<std::mutex> l1(in1.mu);
  std::lock_guard<std::mutex> l2(in2.mu);
  EXPECT_EQ(in1.last_status.counters.received, 500u);
  EXPECT_EQ(in2.last_status.counters.received, 300u);
  EXPECT_EQ(in1.foreign, 0);
  EXPECT_EQ(in2.foreign, 0);
  EXPECT_GT(in1.statuses, 0);
  EXPECT_GT(in2.statuses, 0);
  // A station for machine 2 refuses to send machine 1's setpoints.
  Setpoint wrong;
  wrong.machine_id = 1;
  wrong.period_ns = 1;
  s2.send_setpoint(wrong);
  EXPECT_EQ(s2.stats().setpoints_refused_local, 1u);
}

namespace {
// Time from kill -9 to on_peer_alive(false). The bound is the heartbeat
// liveliness lease (1 s) plus one heartbeat period and timer granularity.
constexpr auto kLossBound = 1500ms;

template <class Inbox>
double wait_loss_s(Inbox& inbox, std::size_t events_before, std::chrono::steady_clock::time_point killed) {
  const bool lost = inbox.wait(5s, [&] {
    for (std::size_t i = events_before; i < inbox.alive_events.size(); ++i) {
      if (!inbox.alive_events[i].first) return true;
    }
    return false;
  });
  if (!lost) return -1.0;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
}
}  // namespace

TEST(LinkFaults, StationDetectsMachineKillAndRestart) {
  RecordingStationInbox inbox;
  StationLink link(options(116), inbox);
  auto machine = (spawn_peer("machine", 116));
  ASSERT_TRUE(link.wait_for_peer(20s));
  std::this_thread::sleep_for(500ms);
  std::size_t before = 0;
  {
    std::lock_guard<std::mutex> lk(inbox.mu);
    before = inbox.alive_events.size();
  }
  const auto killed = std::chrono::steady_clock::now();
  machine->kill_now(SIGKILL);
  const double t = wait_loss_s(inbox, before, killed);
  ASSERT_GT(t, 0.0) << "loss of the machine site never reported";
  std::printf("[ measured ] machine loss detected %.3f s after kill -9\n", t);
  EXPECT_LT(t, std::chrono::duration<double>(kLossBound).count());
  EXPECT_FALSE(link.peer_alive());
  machine = (spawn_peer("machine", 116));
  EXPECT_TRUE(link.wait_for_peer(20s)) << "restarted machine site never seen alive";
  EXPECT_TRUE(link.peer_alive());
}

TEST(LinkFaults, MachineDetectsStationKill) {
  RecordingMachineInbox inbox;
  MachineLink link(options(117), inbox);
  auto station = (spawn_peer("station", 117, {"--count", "100000", "--rate", "100"}));
  ASSERT_TRUE(link.wait_for_peer(20s));
  EXPECT_TRUE(inbox.wait(5s, [&] { return inbox.setpoints.size() > 10; }));
  std::size_t before = 0;
  {
    std::lock_guard<std::mutex> lk(inbox.mu);
    before = inbox.alive_events.size();
  }
  const auto killed = std::chrono::steady_clock::now();
  station->kill_now(SIGKILL);
  const double t = wait_loss_s(inbox, before, killed);
  ASSERT_GT(t, 0.0) << "loss of the station never reported";
  std::printf("[ measured ] station loss detected %.3f s after kill -9\n", t);
  EXPECT_LT(t, std::chrono::duration<double>(kLossBound).count());
  station = (spawn_peer("station", 117, {"--count", "100000", "--rate", "100", "--session", "2"}));
  EXPECT_TRUE(link.wait_for_peer(20s));
}

TEST(LinkFaults, PartitionSwitchReportsLossAndRecovery) {
  RecordingStationInbox inbox;
  LinkOptions o = options(118);
  o.impairment_layer = true;
  StationLink link(o, inbox);
  auto machine = spawn_peer("machine", 118);
  ASSERT_TRUE(link.wait_for_peer(20s));
  link.set_partitioned(true);
  EXPECT_TRUE(inbox.wait(3s, [&] { return !inbox.alive_events.empty() && !inbox.alive_events.back().first; }));
  link.set_partitioned(false);
  EXPECT_TRUE(inbox.wait(5s, [&] { return !inbox.alive_events.empty() && inbox.alive_events.back().first; }));
  EXPECT_GT(link.impairment_stats().dropped_partition, 0u);
}

TEST(LinkRedundancy, RepeatingTheLastSampleDeliversAStreamsLostEnd) {
  // The final sample of a stream is lost (the machine's receive side
  // partitioned while it goes out): nothing later carries it, until the
  // station writes its last sample again.
  RecordingMachineInbox machine_inbox;
  RecordingStationInbox station_inbox;
  LinkOptions mo = options(125);
  mo.impairment_layer = true;
  StationLink station(options(125), station_inbox);
  MachineLink machine(mo, machine_inbox);
  ASSERT_TRUE(station.wait_for_peer(20s));
  ASSERT_TRUE(machine.wait_for_peer(20s));
  Setpoint sp;
  sp.machine_id = 1;
  sp.session_id = 3;
  sp.period_ns = 33'000'000;
  auto send = [&](std::uint64_t seq) {
    sp.sequence = seq;
    sp.source_time_ns = static_cast<std::int64_t>(seq) * sp.period_ns;
    sp.p_M = MachinePoint(1.0 + 0.01 * static_cast<double>(seq), 2.0, 3.0);
    station.send_setpoint(sp);
  };
  for (std::uint64_t k = 0; k < 10; ++k) {
    send(k);
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(machine_inbox.wait(5s, [&] { return machine_inbox.setpoints.size() == 10; }));
  machine.set_partitioned(true);
  send(10);
  for (int i = 0; i < 500 && station.stats().setpoints_sent < 11; ++i) std::this_thread::sleep_for(1ms);
  ASSERT_EQ(station.stats().setpoints_sent, 11u);
  std::this_thread::sleep_for(300ms);  // the receiver has it and drops it; well inside the 1 s lease
  machine.set_partitioned(false);
  EXPECT_GT(machine.impairment_stats().dropped_partition, 0u);
  std::this_thread::sleep_for(200ms);
  {
    std::lock_guard<std::mutex> lk(machine_inbox.mu);
    EXPECT_EQ(machine_inbox.setpoints.size(), 10u) << "the lost end arrived without a repeat";
  }
  station.repeat_last_batch();
  ASSERT_TRUE(machine_inbox.wait(5s, [&] { return machine_inbox.setpoints.size() == 11; }));
  // The publisher counts a write once write() has returned, which can be
  // after the sample reached the reader (intra-host delivery may run inside
  // write()): wait for the count rather than read it at once.
  for (int i = 0; i < 1000 && station.stats().batches_repeated < 1; ++i) std::this_thread::sleep_for(1ms);
  EXPECT_EQ(station.stats().batches_repeated, 1u);
  std::lock_guard<std::mutex> lk(machine_inbox.mu);
  EXPECT_EQ(machine_inbox.setpoints.back().sequence, 10u);
  EXPECT_DOUBLE_EQ(machine_inbox.setpoints.back().p_M.x(), 1.1);
  // The rest of the repeated sample's history was already there: dropped, not delivered twice.
  EXPECT_GE(machine.stats().setpoints_duplicate, 10u);
}

// ---------------------------------------------------- foreign garbage

namespace {

struct RawSample {
  std::vector<std::uint8_t> bytes;
};

// Raw bytes under our type name: what a hostile or broken participant can put
// on the setpoint topic. Keyed like the real type so that it matches.
class RawType final : public eprosima::fastdds::dds::TopicDataType {
 public:
  RawType() {
    setName(GuardedSetpointBatchType().getName());
    m_typeSize = 8192;
    m_isGetKeyDefined = true;
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    auto* s = static_cast<RawSample*>(data);
    if (s->bytes.size() > payload->max_size) return false;
    std::copy(s->bytes.begin(), s->bytes.end(), payload->data);
    payload->length = static_cast<std::uint32_t>(s->bytes.size());
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<uint32_t>(static_cast<RawSample*>(data)->bytes.size()); };
  }
  void* createData() override { return new RawSample(); }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t* h, bool) override {
    *h = eprosima::fastrtps::rtps::InstanceHandle_t();
    h->value[0] = 1;
    return true;
  }
};

class MatchWatch final : public eprosima::fastdds::dds::DataWriterListener {
 public:
  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
    matched = s.current_count;
  }
  std::atomic<int> matched{0};
};

std::vector<std::uint8_t> encode_batch(telemill_idl::SetpointBatch& b) {
  GuardedSetpointBatchType t;
  eprosima::fastrtps::rtps::SerializedPayload_t p(t.m_typeSize);
  t.serialize(&b, &p);
  return std::vector<std::uint8_t>(p.data, p.data + p.length);
}

telemill_idl::SetpointBatch good_batch(std::uint32_t machine, std::uint64_t session, std::uint64_t seq) {
  telemill_idl::SetpointBatch b;
  b.machine_id(machine);
  b.session_id(session);
  b.count(1);
  Setpoint sp;
  sp.sequence = seq;
  sp.period_ns = 1'000'000;
  sp.p_M = MachinePoint(1, 1, 1);
  to_wire(sp, 0, b.history()[0]);
  return b;
}

// A writer matching the reader does not mean the reader has matched the
// writer: a best-effort sample written in between is lost, and a loaded host
// (or ThreadSanitizer) widens that window past any fixed wait. This writes
// another machine's batch, which the reader refuses before its sequence
// filter and delivers to no one, until the reader has counted one. Returns
// the reader's count of such samples then (0: never, within the timeout).
template <class WriteBatch>
std::uint64_t wait_reader_matched(const MachineLink& link, WriteBatch write, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    write(good_batch(2, 1, 1));
    std::this_thread::sleep_for(50ms);
    const std::uint64_t n = link.stats().samples_wrong_machine;
    if (n > 0) return n;
  }
  return 0;
}

}  // namespace

TEST(LinkFaults, ForeignParticipantPublishingGarbageMovesNothing) {
  namespace dds = eprosima::fastdds::dds;
  RecordingMachineInbox inbox;
  MachineLink link(options(119), inbox);

  // The foreign participant: plain Fast DDS, UDP only, our partition (the worst case).
  dds::DomainParticipantQos pq;
  pq.transport().use_builtin_transports = false;
  pq.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipant* p = factory->create_participant(119, pq, nullptr, dds::StatusMask::none());
  ASSERT_NE(p, nullptr);
  dds::TypeSupport ts(new RawType());
  ASSERT_EQ(ts.register_type(p), eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  dds::Topic* topic = p->create_topic("telemill/setpoints", ts.get_type_name(), dds::TOPIC_QOS_DEFAULT);
  dds::PublisherQos pubq;
  pubq.partition().push_back("telemill/m1");
  dds::Publisher* pub = p->create_publisher(pubq);
  dds::DataWriterQos wq;
  wq.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  wq.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  wq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 1;
  MatchWatch watch;
  dds::DataWriter* w = pub->create_datawriter(topic, wq, &watch, dds::StatusMask::publication_matched());
  ASSERT_NE(w, nullptr);
  const auto until = std::chrono::steady_clock::now() + 20s;
  while (watch.matched == 0 && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(10ms);
  ASSERT_GT(watch.matched.load(), 0) << "garbage writer never matched the setpoint reader";
  const std::uint64_t probes = wait_reader_matched(
      link,
      [&](telemill_idl::SetpointBatch b) {
        RawSample s{encode_batch(b)};
        w->write(&s);
      },
      20s);
  ASSERT_GT(probes, 0u) << "the setpoint reader never matched the garbage writer";

  // 0. one valid sample first: the path works before any garbage
  auto ok0 = good_batch(1, 8, 0);
  {
    RawSample s0{encode_batch(ok0)};
    w->write(&s0);
  }
  EXPECT_TRUE(inbox.wait(5s, [&] { return inbox.setpoints.size() >= 1; })) << "valid sample before garbage lost";

  std::mt19937 rng(1234);
  const std::size_t exact = GuardedSetpointBatchType::encoded_length();
  auto send = [&](std::vector<std::uint8_t> bytes) {
    RawSample s{std::move(bytes)};
    w->write(&s);
    std::this_thread::sleep_for(1ms);
  };
  // 2. well-formed encodings of invalid content
  {
    auto b = good_batch(1, 3, 0);
    b.history()[0].p_M().x(std::nan(""));
    send(encode_batch(b));
    b = good_batch(1, 3, 0);
    b.count(200);
    send(encode_batch(b));
    b = good_batch(1, 3, 0);
    b.history()[0].period_ns(-5);
    send(encode_batch(b));
    b = good_batch(2, 3, 0);  // another machine's id
    send(encode_batch(b));
    b = good_batch(1, 3, 0);
    b.history()[0].spindle_rpm(-100);
    send(encode_batch(b));
  }
  std::this_thread::sleep_for(100ms);
  const LinkStats after_invalid = link.stats();
  std::printf("[ measured ] after well-formed invalid samples: refused %llu invalid %llu\n",
              static_cast<unsigned long long>(after_invalid.payloads_refused),
              static_cast<unsigned long long>(after_invalid.samples_invalid));
  // 1. random bytes: short, exact length, oversized
  for (int i = 0; i < 300; ++i) {
    std::size_t n = i % 3 == 0 ? rng() % exact : (i % 3 == 1 ? exact : exact + 1 + rng() % 3000);
    std::vector<std::uint8_t> b(n);
    for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    if (n >= 4 && i % 2 == 0) {  // a valid CDR header makes the decoder go further
      b[0] = 0;
      b[1] = 1;
      b[2] = 0;
      b[3] = 0;
    }
    send(std::move(b));
  }
  // 3. then valid samples again: the reader still works and delivers exactly them
  auto ok1 = good_batch(1, 8, 1);
  send(encode_batch(ok1));
  auto ok2 = good_batch(1, 8, 2);
  send(encode_batch(ok2));
  EXPECT_TRUE(inbox.wait(5s, [&] { return inbox.setpoints.size() >= 3; }));
  std::this_thread::sleep_for(200ms);

  p->delete_contained_entities();
  factory->delete_participant(p);

  std::lock_guard<std::mutex> lk(inbox.mu);
  EXPECT_EQ(inbox.invalid, 0);
  ASSERT_EQ(inbox.setpoints.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(inbox.setpoints[i].session_id, 8u);
    EXPECT_EQ(inbox.setpoints[i].sequence, i);
  }
  const LinkStats s = link.stats();
  EXPECT_GT(s.payloads_refused, 50u);
  EXPECT_GE(s.samples_invalid, 3u);
  EXPECT_GE(s.samples_wrong_machine, probes + 1);
  std::printf("[ measured ] refused %llu payloads, %llu invalid samples, %llu of another machine\n",
              static_cast<unsigned long long>(s.payloads_refused), static_cast<unsigned long long>(s.samples_invalid),
              static_cast<unsigned long long>(s.samples_wrong_machine));
}

namespace {

// A plain Fast DDS participant with one setpoint writer in machine 1's
// partition; deleting it deletes its entities.
class StrangerWriter {
 public:
  explicit StrangerWriter(eprosima::fastdds::dds::DomainId_t domain) {
    namespace dds = eprosima::fastdds::dds;
    dds::DomainParticipantQos pq;
    pq.transport().use_builtin_transports = false;
    pq.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
    p_ =
        dds::DomainParticipantFactory::get_instance()->create_participant(domain, pq, nullptr, dds::StatusMask::none());
    if (p_ == nullptr) return;
    dds::TypeSupport ts(new RawType());
    ts.register_type(p_);
    dds::Topic* topic = p_->create_topic("telemill/setpoints", ts.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    dds::PublisherQos pubq;
    pubq.partition().push_back("telemill/m1");
    dds::Publisher* pub = p_->create_publisher(pubq);
    dds::DataWriterQos wq;
    wq.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    wq.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    wq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    wq.history().depth = 1;
    w_ = pub->create_datawriter(topic, wq, &watch_, dds::StatusMask::publication_matched());
  }
  ~StrangerWriter() {
    if (p_ == nullptr) return;
    p_->delete_contained_entities();
    eprosima::fastdds::dds::DomainParticipantFactory::get_instance()->delete_participant(p_);
  }
  StrangerWriter(const StrangerWriter&) = delete;
  StrangerWriter& operator=(const StrangerWriter&) = delete;

  bool wait_matched(std::chrono::seconds t) {
    const auto until = std::chrono::steady_clock::now() + t;
    while (w_ != nullptr && watch_.matched == 0 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(10ms);
    }
    return w_ != nullptr && watch_.matched > 0;
  }
  void write(telemill_idl::SetpointBatch b) {
    RawSample s{encode_batch(b)};
    w_->write(&s);
  }

 private:
  MatchWatch watch_;  // outlives the writer: the destructor deletes the participant first
  eprosima::fastdds::dds::DomainParticipant* p_{nullptr};
  eprosima::fastdds::dds::DataWriter* w_{nullptr};
};

class ReceiptLog final : public SetpointObserver {
 public:
  void on_setpoint_receipt(const SetpointReceipt& r) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    receipts.push_back(r);
  }
  std::mutex mu;
  std::vector<SetpointReceipt> receipts;
};

}  // namespace

// One writer's stream with a sample whose sequence number has its top bit
// flipped: refused whole (samples_far_ahead), neither a gap nor a new high
// mark, and the stream's next sample follows on. The sample that opened the
// writer's session is marked so (its stamps are not taken as latency).
TEST(LinkFaults, ASampleFarAheadOfItsStreamIsRefusedAndTheStreamGoesOn) {
  RecordingMachineInbox inbox;
  ReceiptLog log;
  MachineLink link(options(129), inbox, &log);
  StrangerWriter w(129);
  ASSERT_TRUE(w.wait_matched(20s)) << "writer never matched the setpoint reader";
  ASSERT_GT(wait_reader_matched(
                link, [&](telemill_idl::SetpointBatch b) { w.write(b); }, 20s),
            0u)
      << "the setpoint reader never matched the writer";
  for (std::uint64_t seq = 1; seq <= 2; ++seq) {
    w.write(good_batch(1, 8, seq));
    ASSERT_TRUE(inbox.wait(5s, [&] { return inbox.setpoints.size() >= seq; })) << "sample " << seq << " lost";
  }
  w.write(good_batch(1, 8, 3 | (std::uint64_t{1} << 63)));
  std::this_thread::sleep_for(100ms);
  w.write(good_batch(1, 8, 3));
  ASSERT_TRUE(inbox.wait(5s, [&] { return inbox.setpoints.size() >= 3; })) << "the stream stopped after the jump";
  std::this_thread::sleep_for(200ms);

  const LinkStats s = link.stats();
  EXPECT_EQ(s.samples_far_ahead, 1u);
  EXPECT_EQ(s.setpoints_missing, 0u);
  EXPECT_EQ(s.setpoints_duplicate, 0u);
  std::lock_guard<std::mutex> lk(inbox.mu);
  ASSERT_EQ(inbox.setpoints.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(inbox.setpoints[i].sequence, i + 1);
  std::lock_guard<std::mutex> lk2(log.mu);
  ASSERT_EQ(log.receipts.size(), 3u);
  EXPECT_TRUE(log.receipts[0].opened);
  EXPECT_FALSE(log.receipts[1].opened);
  EXPECT_FALSE(log.receipts[2].opened);
}

// -------------------------------------------------------- injected delay

namespace {
class LatencyLog final : public SetpointObserver {
 public:
  void on_setpoint_receipt(const SetpointReceipt& r) noexcept override {
    std::lock_guard<std::mutex> lk(mu);
    if (!r.recovered) ms.push_back(static_cast<double>(r.rx_time_ns - r.write_time_ns) * 1e-6);
  }
  std::mutex mu;
  std::vector<double> ms;
};
}  // namespace

TEST(LinkImpairmentProcesses, InjectedDelayIsApplied) {
  RecordingMachineInbox inbox;
  LatencyLog log;
  LinkOptions o = options(120);
  o.impairment = parse_impairment_spec("delay=100ms");
  MachineLink link(o, inbox, &log);
  auto station = spawn_peer("station", 120, {"--count", "500", "--rate", "500"});
  ASSERT_EQ(station->wait_exit(30s), 0);
  std::lock_guard<std::mutex> lk(log.mu);
  ASSERT_GE(log.ms.size(), 490u);
  std::sort(log.ms.begin(), log.ms.end());
  const double p50 = log.ms[log.ms.size() / 2];
  std::printf("[ measured ] delay=100ms: latency min %.3f p50 %.3f max %.3f ms\n", log.ms.front(), p50, log.ms.back());
  EXPECT_GE(log.ms.front(), 100.0);  // never early
  EXPECT_LT(p50, 150.0);             // and not grossly late (functional check, not a benchmark)
  std::lock_guard<std::mutex> lk2(inbox.mu);
  expect_in_order(inbox.setpoints, 500, 1);
}

// ------------------------------------------------------------ profiles

TEST(LinkProfiles, LoadedThroughTheEnvironmentVariable) {
  ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", default_qos_file().c_str(), 1);
  RecordingMachineInbox inbox;
  EXPECT_NO_THROW({ MachineLink link(options(123), inbox); });
  ::unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
}

TEST(LinkProfiles, MissingFileIsNamed) {
  RecordingMachineInbox inbox;
  LinkOptions o = options(124);
  o.qos_file = "no-such-dir/telemill_link.xml";
  try {
    MachineLink link(o, inbox);
    ADD_FAILURE() << "a missing QoS file was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-dir/telemill_link.xml"), std::string::npos) << e.what();
  }
}
