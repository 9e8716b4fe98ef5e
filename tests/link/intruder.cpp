// telemill_link_intruder: a stranger on the machine's partition. A plain
// Fast DDS participant (not one of the project's endpoints) that writes
// well-formed samples of the project's own types, so everything it sends
// passes decoding and validation and only the machine's ownership rules
// stand between it and the mill.
//
// It listens to the machine's status until the machine is RUNNING, waits
// --after, then, by --attack:
//   foreign-session  one setpoint batch with a session id that is not the
//                    live one, starting where the machine is;
//   ahead            one batch of the live session, --ahead sequence numbers
//                    past the last the machine executed;
//   commands         reset, enable, home elsewhere, disable, spindle on, each
//                    waiting for its acknowledgement; then the machine's state;
//                    then an e-stop and the state after it.
// Prints one JSON object (what it wrote, the acks it got, the states seen)
// on stdout and exits 0 when it could carry the attack out, 1 otherwise.

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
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
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TELEMILL_INTRUDER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define TELEMILL_INTRUDER_ASAN 1
#endif
#ifdef TELEMILL_INTRUDER_ASAN
// The link library turns ASan's new-delete-type-mismatch off for libfastrtps
// 2.9.1's RTPSReader destructor (docs/link.md), but this program uses none of
// the object that does it, so the linker leaves it out: the same default here.
extern "C" const char* __asan_default_options() {
  return "new_delete_type_mismatch=0";
}
#endif

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using namespace std::chrono_literals;
using namespace telemill;
using namespace telemill::link;

std::int64_t mono_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

// The latest status and every acknowledgement, from the DDS threads.
class Listening final : public fdds::DataReaderListener, public fdds::DataWriterListener {
 public:
  explicit Listening(std::uint32_t machine_id) : machine_id_(machine_id) {}
  fdds::DataReader* status_reader{nullptr};
  fdds::DataReader* ack_reader{nullptr};

  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    if (r == status_reader) {
      while (r->take_next_sample(&status_wire_, &info) == ReturnCode_t::RETCODE_OK) {
        MachineStatus st;
        if (!info.valid_data || from_wire(status_wire_, machine_id_, st) != WireError::none) continue;
        std::lock_guard<std::mutex> lk(mu);
        status = st;
        cv.notify_all();
      }
    } else if (r == ack_reader) {
      while (r->take_next_sample(&ack_wire_, &info) == ReturnCode_t::RETCODE_OK) {
        CommandAck a;
        if (!info.valid_data || from_wire(ack_wire_, machine_id_, a) != WireError::none) continue;
        std::lock_guard<std::mutex> lk(mu);
        acks.push_back(a);
        cv.notify_all();
      }
    }
  }
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    std::lock_guard<std::mutex> lk(mu);
    matched += s.current_count_change;
    cv.notify_all();
  }

  std::mutex mu;
  std::condition_variable cv;
  std::optional<MachineStatus> status;
  std::vector<CommandAck> acks;
  int matched{0};

 private:
  const std::uint32_t machine_id_;
  telemill_idl::MachineStatusWire status_wire_;
  telemill_idl::CommandAckWire ack_wire_;
};

// Owns the participant and so every entity in it; declared after the
// listeners, so it is destroyed (and the entities with it) before them.
class Participant {
 public:
  Participant(int domain) {
    fdds::DomainParticipantQos pq;
    pq.name("telemill-intruder");
    pq.transport().use_builtin_transports = false;
    pq.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
    p_ = fdds::DomainParticipantFactory::get_instance()->create_participant(static_cast<fdds::DomainId_t>(domain), pq,
                                                                            nullptr, fdds::StatusMask::none());
    if (p_ == nullptr) throw std::runtime_error("cannot create a participant on domain " + std::to_string(domain));
  }
  ~Participant() {
    p_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p_);
  }
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  fdds::DomainParticipant* operator->() const { return p_; }
  fdds::DomainParticipant* get() const { return p_; }

 private:
  fdds::DomainParticipant* p_{nullptr};
};

template <class T>
T* must(T* entity, const std::string& what) {
  if (entity == nullptr) throw std::runtime_error("cannot create " + what);
  return entity;
}

fdds::Topic* topic(Participant& p, fdds::TypeSupport ts, const char* name) {
  if (ts.register_type(p.get()) != ReturnCode_t::RETCODE_OK) throw std::runtime_error("cannot register a type");
  return must(p->create_topic(name, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT), std::string("topic ") + name);
}

void set_qos(fdds::DataWriterQos& q, bool reliable, int depth) {
  q.reliability().kind = reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  q.data_sharing().off();
}
void set_qos(fdds::DataReaderQos& q, bool reliable, int depth) {
  q.reliability().kind = reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  q.data_sharing().off();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"telemill_link_intruder: a stranger writing well-formed samples into a machine's partition"};
  int domain = 0;
  std::uint32_t machine_id = 1;
  std::string attack;
  double after_s = 2.0;
  double wait_s = 60.0;
  std::uint64_t ahead = 1000;
  cli.add_option("--domain", domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
  cli.add_option("--machine-id", machine_id, "the machine to intrude on")->capture_default_str();
  cli.add_option("--attack", attack, "foreign-session, ahead or commands")
      ->required()
      ->check(CLI::IsMember({"foreign-session", "ahead", "commands"}));
  cli.add_option("--after", after_s, "seconds to wait after the machine is first seen RUNNING")->capture_default_str();
  cli.add_option("--wait", wait_s, "give up when the machine is not RUNNING within this many seconds")
      ->capture_default_str();
  cli.add_option("--ahead", ahead, "attack ahead: sequence numbers past the machine's last executed")
      ->capture_default_str();
  CLI11_PARSE(cli, argc, argv);

  nlohmann::json report{{"attack", attack}};
  int rc = 1;
  try {
    Listening listening(machine_id);
    Participant p(domain);
    const std::string partition = "telemill/m" + std::to_string(machine_id);
    fdds::PublisherQos pubq;
    pubq.partition().push_back(partition.c_str());
    fdds::SubscriberQos subq;
    subq.partition().push_back(partition.c_str());
    fdds::Publisher* pub = must(p->create_publisher(pubq), "publisher");
    fdds::Subscriber* sub = must(p->create_subscriber(subq), "subscriber");

    fdds::Topic* setpoints = topic(p, fdds::TypeSupport(new GuardedSetpointBatchType()), "telemill/setpoints");
    fdds::Topic* status = topic(p, fdds::TypeSupport(new GuardedStatusType()), "telemill/status");
    fdds::Topic* commands = topic(p, fdds::TypeSupport(new GuardedCommandType()), "telemill/commands");
    fdds::Topic* acks = topic(p, fdds::TypeSupport(new GuardedAckType()), "telemill/acks");

    fdds::DataReaderQos rq;
    set_qos(rq, false, 4);
    listening.status_reader =
        must(sub->create_datareader(status, rq, &listening, fdds::StatusMask::data_available()), "status reader");
    set_qos(rq, true, 64);
    listening.ack_reader =
        must(sub->create_datareader(acks, rq, &listening, fdds::StatusMask::data_available()), "ack reader");
    fdds::DataWriterQos wq;
    set_qos(wq, false, 1);
    fdds::DataWriter* sp_writer = must(
        pub->create_datawriter(setpoints, wq, &listening, fdds::StatusMask::publication_matched()), "setpoint writer");
    set_qos(wq, true, 64);
    wq.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 1'000'000);
    fdds::DataWriter* cmd_writer = must(
        pub->create_datawriter(commands, wq, &listening, fdds::StatusMask::publication_matched()), "command writer");

    // 1. The machine running a live stream, and both our writers matched.
    std::unique_lock<std::mutex> lk(listening.mu);
    const bool running = listening.cv.wait_for(lk, std::chrono::duration<double>(wait_s), [&] {
      return listening.status && listening.status->state == MachineState::running && listening.matched >= 2;
    });
    if (!running) {
      report["error"] = listening.status ? "machine never RUNNING with both writers matched (state " +
                                               std::string(to_string(listening.status->state)) + ")"
                                         : std::string("no status from the machine");
      lk.unlock();
    } else {
      lk.unlock();
      std::this_thread::sleep_for(std::chrono::duration<double>(after_s));
      lk.lock();
      const MachineStatus live = *listening.status;
      lk.unlock();
      report["live"] = {{"state", std::string(to_string(live.state))},
                        {"session_id", live.session_id},
                        {"last_sequence", live.last_sequence}};

      if (attack == "foreign-session" || attack == "ahead") {
        telemill_idl::SetpointBatch b;
        b.machine_id(machine_id);
        Setpoint sp;
        sp.machine_id = machine_id;
        sp.period_ns = 33'333'333;
        sp.p_M = live.motor_p_M;  // where the machine is: a stream could start here
        if (attack == "foreign-session") {
          b.session_id(live.session_id ^ 0x5eed'0000'0000ULL);
          sp.sequence = 1;
        } else {
          b.session_id(live.session_id);
          sp.sequence = live.last_sequence + ahead;
        }
        sp.session_id = b.session_id();
        sp.source_time_ns = mono_ns();
        b.count(1);
        to_wire(sp, mono_ns(), b.history()[0]);
        const bool written = sp_writer->write(&b);
        report["written"] = {{"session_id", b.session_id()}, {"sequence", sp.sequence}, {"ok", written}};
        rc = written ? 0 : 1;
      } else {
        auto send = [&](CommandType type, std::uint64_t id, MachinePoint at, bool flag, double value) {
          Command c;
          c.machine_id = machine_id;
          c.command_id = id;
          c.type = type;
          c.p_M = at;
          c.flag = flag;
          c.value = value;
          telemill_idl::CommandWire w;
          to_wire(c, w);
          const bool written = cmd_writer->write(&w);
          nlohmann::json r = {{"type", std::string(to_string(type))}, {"command_id", id}, {"written", written}};
          std::unique_lock<std::mutex> l(listening.mu);
          const bool acked = listening.cv.wait_for(l, 5s, [&] {
            for (const CommandAck& a : listening.acks) {
              if (a.command_id == id) return true;
            }
            return false;
          });
          r["acked"] = acked;
          for (const CommandAck& a : listening.acks) {
            if (a.command_id != id) continue;
            r["accepted"] = a.accepted;
            r["reason"] = std::string(to_string(a.reason));
            r["state_after"] = std::string(to_string(a.state_after));
          }
          return r;
        };
        const MachinePoint elsewhere = live.motor_p_M + MachineVec(5.0, 5.0, 0.0);
        const std::uint64_t base = 0x7E57'0000ULL;
        nlohmann::json refused = nlohmann::json::array();
        refused.push_back(send(CommandType::reset, base + 1, {}, false, 0.0));
        refused.push_back(send(CommandType::enable, base + 2, {}, false, 0.0));
        refused.push_back(send(CommandType::home, base + 3, elsewhere, false, 0.0));
        refused.push_back(send(CommandType::disable, base + 4, {}, false, 0.0));
        refused.push_back(send(CommandType::spindle, base + 5, {}, true, 1000.0));
        report["commands"] = refused;
        // A status published after the last refusal: still the live stream's.
        std::this_thread::sleep_for(200ms);
        lk.lock();
        report["state_after_commands"] = std::string(to_string(listening.status->state));
        lk.unlock();
        report["estop"] = send(CommandType::estop, base + 9, {}, false, 0.0);
        lk.lock();
        listening.cv.wait_for(lk, 3s, [&] { return listening.status->state == MachineState::estop; });
        report["state_after_estop"] = std::string(to_string(listening.status->state));
        lk.unlock();
        rc = 0;
      }
      // Let a best-effort sample leave before the participant goes.
      std::this_thread::sleep_for(500ms);
    }
  } catch (const std::exception& e) {
    report["error"] = e.what();
    rc = 1;
  }
  std::printf("%s\n", report.dump().c_str());
  return rc;
}
