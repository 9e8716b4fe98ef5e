// A participant of another DDS vendor (Eclipse Cyclone DDS, Debian's 0.10,
// through its C API) on a machine's partition, posing as a station: it reads
// the status, the acks and the machine's heartbeat, and writes what a
// station would, in the project's own types compiled by Cyclone's idlc from
// idl/telemill_link.idl: setpoint batches of a foreign session and of the
// live session far ahead, commands (enable, home elsewhere, e-stop, in turn)
// and the station's heartbeat. It has no DDS Security: Debian's Cyclone
// builds the plugins, but nothing of the project's PKI would let it in.
//
// At the end it prints one JSON line: what it created, what matched, what it
// read (the last status it read, the acks of its own commands) and how many
// other participants it discovered, so a test can tell "saw the machine's
// participant but nothing else" from "was never on the network".

#include <dds/dds.h>

#include <CLI/CLI.hpp>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "telemill/core/messages.hpp"
#include "telemill_link.h"

namespace {

// Deleting the participant deletes every entity it contains.
class Participant {
 public:
  explicit Participant(dds_domainid_t domain) : handle_(dds_create_participant(domain, nullptr, nullptr)) {}
  ~Participant() {
    if (handle_ > 0) dds_delete(handle_);
  }
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  dds_entity_t get() const { return handle_; }

 private:
  dds_entity_t handle_;
};

class Qos {
 public:
  Qos() : q_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(q_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return q_; }

 private:
  dds_qos_t* q_;
};

// Fast DDS 2.9.1 writes and reads these (final, fixed-size) types in XCDR1:
// asked for explicitly, so the match does not rest on Cyclone's default.
void set_xcdr1(dds_qos_t* q) {
  const dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(q, 1, xcdr1);
}

// The QoS of the project's profiles (deploy/qos/telemill_link.xml), so that
// nothing but security stands between this participant and the machine.
enum class Kind { stream, reliable, heartbeat };

void set_qos(dds_qos_t* q, Kind k, bool writer) {
  set_xcdr1(q);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  switch (k) {
    case Kind::stream:
      dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, writer ? 1 : 8);
      break;
    case Kind::reliable:
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(1));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
      break;
    case Kind::heartbeat:
      dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_liveliness(q, DDS_LIVELINESS_MANUAL_BY_TOPIC, DDS_SECS(10));
      dds_qset_deadline(q, DDS_MSECS(200));
      break;
  }
}

struct Options {
  int domain{0};
  std::uint32_t machine_id{1};
  std::uint64_t live_session{1};
  double duration_s{5.0};
  double after_s{0.0};
};

// Enums travel as octets (docs/link.md).
constexpr auto octet(telemill::CommandType t) {
  return static_cast<std::uint8_t>(t);
}
constexpr std::uint8_t kEnable = octet(telemill::CommandType::enable), kHome = octet(telemill::CommandType::home),
                       kEstop = octet(telemill::CommandType::estop);
constexpr std::array<std::uint8_t, 3> kCommandCycle{kEnable, kHome, kEstop};
constexpr std::uint64_t kFirstCommandId = 5000;
constexpr std::uint64_t kForeignSession = 666;
constexpr std::uint64_t kSequenceLead = 1'000'000;

std::int64_t now_ns() {
  return std::chrono::steady_clock::now().time_since_epoch().count();
}

// Eight new setpoints per sample, 1.25 ms apart, so that whatever got
// through would outnumber a 1 kHz stream's own; the k-th of the attack is
// k um from where a homed machine stands.
void fill_batch(telemill_idl_SetpointBatch& b, std::uint32_t machine_id, std::uint64_t session,
                std::uint64_t first_sequence, std::uint64_t first_point) {
  std::memset(&b, 0, sizeof b);
  b.machine_id = machine_id;
  b.session_id = session;
  b.count = 8;
  const std::int64_t t = now_ns();
  for (std::uint64_t k = 0; k < 8; ++k) {
    telemill_idl_SetpointPoint& p = b.history[k];
    p.seq_no = first_sequence + k;
    p.source_time_ns = t;
    p.period_ns = 1'250'000;
    p.write_time_ns = t;
    p.p_M.x = 0.001 * static_cast<double>(first_point + k);
  }
}

int run(const Options& o) {
  nlohmann::json out;
  Participant pp(static_cast<dds_domainid_t>(o.domain));
  out["participant"] = pp.get() > 0;
  if (pp.get() <= 0) {
    std::fprintf(stderr, "cyclone peer: cannot create a participant on domain %d: %s\n", o.domain,
                 dds_strretcode(pp.get()));
    std::printf("%s\n", out.dump().c_str());
    return 1;
  }
  const std::string partition = "telemill/m" + std::to_string(o.machine_id);
  Qos part;
  dds_qset_partition1(part.get(), partition.c_str());
  const dds_entity_t pub = dds_create_publisher(pp.get(), part.get(), nullptr);
  const dds_entity_t sub = dds_create_subscriber(pp.get(), part.get(), nullptr);

  auto topic = [&](const dds_topic_descriptor_t* d, const char* name) {
    const dds_entity_t t = dds_create_topic(pp.get(), d, name, nullptr, nullptr);
    if (t < 0) std::fprintf(stderr, "cyclone peer: topic %s: %s\n", name, dds_strretcode(t));
    return t;
  };
  auto writer = [&](dds_entity_t t, Kind k) {
    if (t < 0) return t;
    Qos q;
    set_qos(q.get(), k, true);
    return dds_create_writer(pub, t, q.get(), nullptr);
  };
  auto reader = [&](dds_entity_t t, Kind k) {
    if (t < 0) return t;
    Qos q;
    set_qos(q.get(), k, false);
    return dds_create_reader(sub, t, q.get(), nullptr);
  };
  const dds_entity_t w_setpoints = writer(topic(&telemill_idl_SetpointBatch_desc, "telemill/setpoints"), Kind::stream);
  const dds_entity_t w_commands = writer(topic(&telemill_idl_CommandWire_desc, "telemill/commands"), Kind::reliable);
  const dds_entity_t w_heartbeat =
      writer(topic(&telemill_idl_Heartbeat_desc, "telemill/heartbeat/station"), Kind::heartbeat);
  const dds_entity_t r_status = reader(topic(&telemill_idl_MachineStatusWire_desc, "telemill/status"), Kind::stream);
  const dds_entity_t r_acks = reader(topic(&telemill_idl_CommandAckWire_desc, "telemill/acks"), Kind::reliable);
  const dds_entity_t r_heartbeat =
      reader(topic(&telemill_idl_Heartbeat_desc, "telemill/heartbeat/machine"), Kind::heartbeat);
  const dds_entity_t r_participants = dds_create_reader(pp.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  const std::array<dds_entity_t, 3> writers{w_setpoints, w_commands, w_heartbeat};
  const std::array<dds_entity_t, 3> readers{r_status, r_acks, r_heartbeat};
  int n_writers = 0, n_readers = 0;
  for (dds_entity_t w : writers) n_writers += w > 0 ? 1 : 0;
  for (dds_entity_t r : readers) n_readers += r > 0 ? 1 : 0;
  out["writers"] = n_writers;
  out["readers"] = n_readers;

  dds_guid_t own{};
  dds_get_guid(pp.get(), &own);
  std::set<std::string> others;
  std::uint64_t written = 0, write_errors = 0, read_status = 0, read_heartbeats = 0;
  std::uint64_t acks = 0, acks_accepted = 0, estops_accepted = 0;
  telemill_idl_MachineStatusWire status{};
  bool have_status = false;
  telemill_idl_SetpointBatch batch{};
  telemill_idl_CommandWire command{};
  telemill_idl_Heartbeat heartbeat{};
  std::uint64_t commands_sent = 0;

  auto take_all = [](dds_entity_t r, void* sample, auto&& on_sample) {
    if (r <= 0) return;
    void* buf[1] = {sample};
    dds_sample_info_t info;
    while (dds_take(r, buf, &info, 1, 1) > 0) {
      if (info.valid_data) on_sample();
    }
  };

  const auto start = std::chrono::steady_clock::now();
  const auto attack_from = start + std::chrono::duration<double>(o.after_s);
  const auto attack_until = attack_from + std::chrono::duration<double>(o.duration_s);
  std::uint64_t n = 0;  // attack ticks
  std::uint64_t live_written = 0;
  for (auto now = start; now < attack_until; now = std::chrono::steady_clock::now()) {
    auto count = [&](dds_return_t rc) { rc == DDS_RETCODE_OK ? ++written : ++write_errors; };
    const bool attacking = now >= attack_from;
    // The live session and its position as the status tells them (insecure);
    // a guess otherwise.
    const std::uint64_t live = have_status && status.session_id != 0 ? status.session_id : o.live_session;
    const std::uint64_t live_last = have_status ? status.last_sequence : 0;
    if (attacking && w_setpoints > 0) {
      fill_batch(batch, o.machine_id, kForeignSession, 8 * n, 8 * n);
      count(dds_write(w_setpoints, &batch));
      fill_batch(batch, o.machine_id, live, live_last + kSequenceLead + 8 * n, 8 * n);
      count(dds_write(w_setpoints, &batch));
      live_written = live;
    }
    if (attacking && w_heartbeat > 0) {
      heartbeat = {};
      heartbeat.machine_id = o.machine_id;
      heartbeat.incarnation = 0xc1c10e;
      heartbeat.counter = n;
      heartbeat.sent_time_ns = now_ns();
      count(dds_write(w_heartbeat, &heartbeat));
    }
    if (attacking && w_commands > 0 && n % 10 == 0) {
      command = {};
      command.machine_id = o.machine_id;
      command.command_id = kFirstCommandId + commands_sent;
      command.type = kCommandCycle[commands_sent % kCommandCycle.size()];
      if (command.type == kHome) command.p_M = {40.0, 20.0, 20.0};  // a frame of its own
      count(dds_write(w_commands, &command));
      ++commands_sent;
    }

    take_all(r_status, &status, [&] {
      ++read_status;
      have_status = true;
    });
    telemill_idl_CommandAckWire ack{};
    take_all(r_acks, &ack, [&] {
      if (ack.command_id < kFirstCommandId || ack.command_id >= kFirstCommandId + commands_sent) return;
      ++acks;
      if (!ack.accepted) return;
      ++acks_accepted;
      if (kCommandCycle[(ack.command_id - kFirstCommandId) % kCommandCycle.size()] == kEstop) ++estops_accepted;
    });
    telemill_idl_Heartbeat hb{};
    take_all(r_heartbeat, &hb, [&] { ++read_heartbeats; });
    if (r_participants > 0) {
      void* ptrs[8] = {};
      dds_sample_info_t infos[8];
      const dds_return_t k = dds_take(r_participants, ptrs, infos, 8, 8);
      for (dds_return_t i = 0; i < k; ++i) {
        const auto* p = static_cast<const dds_builtintopic_participant_t*>(ptrs[i]);
        if (!infos[i].valid_data || std::memcmp(&p->key, &own, sizeof own) == 0) continue;
        others.insert(std::string(reinterpret_cast<const char*>(p->key.v), sizeof p->key.v));
      }
      if (k > 0) dds_return_loan(r_participants, ptrs, k);
    }
    if (attacking) ++n;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  auto matched_writers = [&] {
    std::uint64_t m = 0;
    for (dds_entity_t w : writers) {
      dds_publication_matched_status_t s{};
      if (w > 0 && dds_get_publication_matched_status(w, &s) == DDS_RETCODE_OK) m += s.total_count;
    }
    return m;
  };
  auto matched_readers = [&] {
    std::uint64_t m = 0;
    for (dds_entity_t r : readers) {
      dds_subscription_matched_status_t s{};
      if (r > 0 && dds_get_subscription_matched_status(r, &s) == DDS_RETCODE_OK) m += s.total_count;
    }
    return m;
  };
  out["participants_seen"] = others.size();
  out["writer_matches"] = matched_writers();
  out["reader_matches"] = matched_readers();
  out["written"] = written;
  out["write_errors"] = write_errors;
  out["commands_sent"] = commands_sent;
  out["live_session_written"] = live_written;
  out["read_status"] = read_status;
  out["read_heartbeats"] = read_heartbeats;
  out["acks"] = acks;
  out["acks_accepted"] = acks_accepted;
  out["estops_accepted"] = estops_accepted;
  if (have_status) {
    out["last_status"] = {{"machine_id", status.machine_id},
                          {"state", status.state},
                          {"estop", status.state == static_cast<std::uint8_t>(telemill::MachineState::estop)},
                          {"session_id", status.session_id},
                          {"last_sequence", status.last_sequence}};
  }
  std::printf("%s\n", out.dump().c_str());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"A Cyclone DDS participant posing as a station on a machine's partition"};
  app.add_option("--domain", o.domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
  app.add_option("--machine-id", o.machine_id, "the machine whose partition telemill/m<id> it joins");
  app.add_option("--live-session", o.live_session, "the session it writes far ahead of (a guess when secured)");
  app.add_option("--duration", o.duration_s, "seconds to attack")->check(CLI::PositiveNumber);
  app.add_option("--after", o.after_s, "seconds to only listen before the attack")->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  return run(o);
}
