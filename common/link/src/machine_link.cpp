#include "telemill/link/machine_link.hpp"

#include <spdlog/spdlog.h>

#include <semaphore>

#include "dds_support.hpp"
#include "telemill/link/convert.hpp"
#include "telemill/link/mpsc_queue.hpp"
#include "telemill/link/redundancy.hpp"

namespace telemill::link {

using namespace detail;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// The writer of a sample as DDS delivered it (not from the payload).
Origin origin_of(const dds::SampleInfo& info) noexcept {
  Origin o;
  const auto& g = info.sample_identity.writer_guid();
  for (std::size_t i = 0; i < 12; ++i) o.guid[i] = g.guidPrefix.value[i];
  for (std::size_t i = 0; i < 4; ++i) o.guid[12 + i] = g.entityId.value[i];
  return o;
}

// Setpoints and commands from the station, validated, expanded from the
// redundancy history and de-duplicated before the inbox sees them.
class MachineReaders final : public dds::DataReaderListener {
 public:
  MachineReaders(std::uint32_t machine_id, MachineInbox& inbox, SetpointObserver* observer, LinkCounters& c)
      : machine_id_(machine_id), inbox_(inbox), observer_(observer), c_(c) {}

  dds::DataReader* setpoint_reader{nullptr};
  dds::DataReader* command_reader{nullptr};

  void on_data_available(dds::DataReader* reader) override {
    if (reader == setpoint_reader) {
      take_setpoints(reader);
    } else if (reader == command_reader) {
      take_commands(reader);
    }
  }
  static dds::StatusMask mask() { return dds::StatusMask::data_available(); }

 private:
  void take_setpoints(dds::DataReader* reader) {
    // One listener thread per reader at a time in practice, but the filter's
    // state is small and a lock here costs nothing on the DDS thread.
    std::lock_guard<std::mutex> lk(setpoint_mu_);
    dds::SampleInfo info;
    while (reader->take_next_sample(&batch_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;  // unregister / dispose notices
      const std::int64_t rx_ns = steady_ns();
      const WireError e = check_batch(batch_, machine_id_);
      if (e != WireError::none) {
        LinkCounters::inc(e == WireError::wrong_machine ? c_.samples_wrong_machine : c_.samples_invalid);
        continue;
      }
      const Origin writer = origin_of(info);
      const std::size_t n = batch_.count();
      if (!filter_.plausible(writer, batch_.session_id(), batch_.history()[0].seq_no(),
                             batch_.history()[n - 1].seq_no())) {
        LinkCounters::inc(c_.samples_far_ahead);
        continue;
      }
      LinkCounters::inc(c_.batches_received);
      const bool joined = filter_.known(writer, batch_.session_id());
      for (std::size_t i = 0; i < n; ++i) {
        const auto& p = batch_.history()[i];
        std::uint64_t missing = 0;
        if (filter_.accept(writer, batch_.session_id(), p.seq_no(), missing) == SequenceFilter::Verdict::duplicate) {
          LinkCounters::inc(c_.setpoints_duplicate);
          continue;
        }
        if (missing > 0) LinkCounters::inc(c_.setpoints_missing, missing);
        Setpoint sp;
        (void)from_wire(p, batch_.machine_id(), batch_.session_id(), sp);  // checked by check_batch
        sp.origin = writer;
        const bool recovered = i + 1 < n;
        if (recovered) LinkCounters::inc(c_.setpoints_recovered);
        LinkCounters::inc(c_.setpoints_delivered);
        if (observer_ != nullptr) {
          observer_->on_setpoint_receipt(
              SetpointReceipt{batch_.session_id(), p.seq_no(), p.write_time_ns(), rx_ns, recovered, !joined});
        }
        inbox_.on_setpoint(sp, MonoTime{rx_ns});
      }
    }
  }

  void take_commands(dds::DataReader* reader) {
    dds::SampleInfo info;
    while (reader->take_next_sample(&command_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      Command c;
      const WireError e = from_wire(command_, machine_id_, c);
      if (e != WireError::none) {
        LinkCounters::inc(e == WireError::wrong_machine ? c_.samples_wrong_machine : c_.samples_invalid);
        continue;
      }
      LinkCounters::inc(c_.commands_received);
      c.origin = origin_of(info);
      inbox_.on_command(c, MonoTime{steady_ns()});
    }
  }

  const std::uint32_t machine_id_;
  MachineInbox& inbox_;
  SetpointObserver* observer_;
  LinkCounters& c_;
  std::mutex setpoint_mu_;
  SequenceFilter filter_;
  telemill_idl::SetpointBatch batch_;
  telemill_idl::CommandWire command_;
};

}  // namespace

struct MachineLink::Impl {
  Impl(const LinkOptions& o, MachineInbox& inbox, SetpointObserver* observer)
      : opts(o),
        readers(o.machine_id, inbox, observer, counters),
        monitor(o.machine_id, o.heartbeat_period, o.peer_lease, counters,
                [&inbox](bool alive, MonoTime at) { inbox.on_peer_alive(alive, at); }, /*single_peer=*/false,
                [&inbox](const LinkQuality& q) { inbox.on_link_quality(q); },
                [&inbox](const Origin& participant, MonoTime at) { inbox.on_peer_lost(participant, at); }),
        session(o, "telemill-machine-m" + std::to_string(o.machine_id)) {
    topics.create(session, o, kMachineHeartbeatTopic, kStationHeartbeatTopic);

    status_writer =
        session.make_writer(topics.status.get(), "telemill_status_writer", &status_watch, WriterWatch::mask());
    ack_writer = session.make_writer(topics.ack.get(), "telemill_ack_writer", &ack_watch, WriterWatch::mask());
    hb_writer = session.make_writer(topics.own_hb.get(), "telemill_heartbeat_writer", &hb_watch, WriterWatch::mask());
    setpoint_reader =
        session.make_reader(topics.setpoint.get(), "telemill_setpoint_reader", &readers, MachineReaders::mask());
    command_reader =
        session.make_reader(topics.command.get(), "telemill_command_reader", &readers, MachineReaders::mask());
    readers.setpoint_reader = setpoint_reader.get();
    readers.command_reader = command_reader.get();
    peer_hb_reader =
        session.make_reader(topics.peer_hb.get(), "telemill_heartbeat_reader", &monitor, PeerMonitor::mask());
    monitor.set_max_lease(session.reader_lease("telemill_heartbeat_reader"));
    monitor.attach(hb_writer.get());
    monitor.start();
    publisher = std::thread([this] { publish_loop(); });
  }

  ~Impl() {
    stop.store(true, std::memory_order_release);
    wake.release();
    if (publisher.joinable()) publisher.join();
    monitor.stop();
    session.stop_impairment();
  }

  void publish_loop() {
    MachineStatus st;
    CommandAck ack;
    telemill_idl::CommandAckWire ack_wire;
    while (!stop.load(std::memory_order_acquire)) {
      (void)wake.try_acquire_for(std::chrono::milliseconds(100));
      // Acks first: they answer a command the operator is waiting on.
      while (acks.try_pop(ack)) {
        to_wire(ack, ack_wire);
        if (ack_writer->write(&ack_wire)) LinkCounters::inc(counters.acks_sent);
      }
      // Only the newest status matters; older ones still queued are skipped.
      bool have = false;
      while (statuses.try_pop(st)) have = true;
      if (have) {
        st.link_round_trip_ms = monitor.alive() ? static_cast<double>(monitor.recent_round_trip_ns()) * 1e-6 : 0.0;
        to_wire(st, status_wire);
        if (status_writer->write(&status_wire)) LinkCounters::inc(counters.status_sent);
      }
    }
  }

  LinkOptions opts;
  LinkCounters counters;
  telemill_idl::MachineStatusWire status_wire;  // publisher thread only
  BoundedQueue<MachineStatus, 16> statuses;
  BoundedQueue<CommandAck, 64> acks;
  std::counting_semaphore<(1 << 30)> wake{0};
  std::atomic<bool> stop{false};

  WriterWatch status_watch, ack_watch, hb_watch;
  MachineReaders readers;
  PeerMonitor monitor;

  DomainSession session;
  EndpointTopics topics;
  WriterPtr status_writer, ack_writer, hb_writer;
  ReaderPtr setpoint_reader, command_reader, peer_hb_reader;
  std::thread publisher;
};

MachineLink::MachineLink(const LinkOptions& options, MachineInbox& inbox, SetpointObserver* observer)
    : impl_(std::make_unique<Impl>(options, inbox, observer)) {}

MachineLink::~MachineLink() = default;

void MachineLink::publish_status(const MachineStatus& st) noexcept {
  if (!impl_->statuses.try_push(st)) {
    LinkCounters::inc(impl_->counters.status_dropped_local);
    return;
  }
  impl_->wake.release();
}

void MachineLink::publish_ack(const CommandAck& ack) noexcept {
  if (!impl_->acks.try_push(ack)) {
    LinkCounters::inc(impl_->counters.acks_dropped_local);
    return;
  }
  impl_->wake.release();
}

bool MachineLink::peer_alive() const noexcept {
  return impl_->monitor.alive();
}

bool MachineLink::wait_for_peer(std::chrono::nanoseconds timeout) const {
  return detail::wait_for_peer(impl_->monitor, impl_->status_watch, impl_->ack_watch, timeout);
}

LinkQuality MachineLink::link_quality() const {
  return impl_->monitor.quality();
}

LinkStats MachineLink::stats() const noexcept {
  return impl_->counters.snapshot(impl_->topics.payloads_refused());
}

bool MachineLink::has_impairment_layer() const noexcept {
  return impl_->session.impairment() != nullptr;
}

void MachineLink::set_partitioned(bool on) noexcept {
  detail::set_partitioned(impl_->session, on);
}

ImpairmentStats MachineLink::impairment_stats() const {
  return detail::impairment_stats(impl_->session);
}

RoundTripStats MachineLink::round_trip() const {
  return impl_->monitor.round_trip();
}

}  // namespace telemill::link
