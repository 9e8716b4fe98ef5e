// Foreign participants on our topics, between real processes: a plain Fast
// DDS participant writing garbage and well-formed but invalid samples in our
// partition, and a writer whose stream jumps far ahead.

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <gtest/gtest.h>

#include <cmath>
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

#include "link_processes.hpp"
#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"
#include "telemill/link/machine_link.hpp"

using namespace telemill;
using namespace telemill::link;
using namespace telemill::link::test;
using namespace std::chrono_literals;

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
