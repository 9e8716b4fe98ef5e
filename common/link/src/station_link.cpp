#include "telemill/link/station_link.hpp"

#include <spdlog/spdlog.h>

#include <semaphore>

#include "dds_support.hpp"
#include "telemill/link/convert.hpp"
#include "telemill/link/mpsc_queue.hpp"
#include "telemill/link/redundancy.hpp"

namespace telemill::link {

using namespace detail;
using eprosima::fastrtps::types::ReturnCode_t;

static_assert(kMaxHistory == kHistoryMax, "redundancy bound and IDL array bound differ");

namespace {

struct QueuedSetpoint {
  Setpoint sp{};
  std::int64_t write_time_ns{0};
};

// Status and acks from the machine site, validated before the inbox sees them.
class StationReaders final : public dds::DataReaderListener {
 public:
  StationReaders(std::uint32_t machine_id, StationInbox& inbox, LinkCounters& c)
      : machine_id_(machine_id), inbox_(inbox), c_(c) {}

  dds::DataReader* status_reader{nullptr};
  dds::DataReader* ack_reader{nullptr};

  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    if (reader == status_reader) {
      while (reader->take_next_sample(&status_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        MachineStatus st;
        const WireError e = from_wire(status_, machine_id_, st);
        if (count_error(e)) continue;
        LinkCounters::inc(c_.status_received);
        inbox_.on_status(st, MonoTime{steady_ns()});
      }
    } else if (reader == ack_reader) {
      while (reader->take_next_sample(&ack_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        CommandAck a;
        const WireError e = from_wire(ack_, machine_id_, a);
        if (count_error(e)) continue;
        LinkCounters::inc(c_.acks_received);
        inbox_.on_ack(a, MonoTime{steady_ns()});
      }
    }
  }
  static dds::StatusMask mask() { return dds::StatusMask::data_available(); }

 private:
  bool count_error(WireError e) {
    if (e == WireError::none) return false;
    LinkCounters::inc(e == WireError::wrong_machine ? c_.samples_wrong_machine : c_.samples_invalid);
    return true;
  }
  const std::uint32_t machine_id_;
  StationInbox& inbox_;
  LinkCounters& c_;
  telemill_idl::MachineStatusWire status_;  // only touched on the listener thread of its reader
  telemill_idl::CommandAckWire ack_;
};

}  // namespace

struct StationLink::Impl {
  Impl(const LinkOptions& o, StationInbox& inbox)
      : opts(o),
        history(o.setpoint_history),
        readers(o.machine_id, inbox, counters),
        monitor(o.machine_id, o.heartbeat_period, o.peer_lease, counters,
                [&inbox](bool alive, MonoTime at) { inbox.on_peer_alive(alive, at); }, /*single_peer=*/true),
        session(o, "telemill-station-m" + std::to_string(o.machine_id)) {
    topics.create(session, o, kStationHeartbeatTopic, kMachineHeartbeatTopic);

    setpoint_writer =
        session.make_writer(topics.setpoint.get(), "telemill_setpoint_writer", &setpoint_watch, WriterWatch::mask());
    command_writer =
        session.make_writer(topics.command.get(), "telemill_command_writer", &command_watch, WriterWatch::mask());
    hb_writer = session.make_writer(topics.own_hb.get(), "telemill_heartbeat_writer", &hb_watch, WriterWatch::mask());
    status_reader =
        session.make_reader(topics.status.get(), "telemill_status_reader", &readers, StationReaders::mask());
    ack_reader = session.make_reader(topics.ack.get(), "telemill_ack_reader", &readers, StationReaders::mask());
    readers.status_reader = status_reader.get();
    readers.ack_reader = ack_reader.get();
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
    // members now die in reverse order: readers and writers, topics, then the
    // session (participant) and last the listeners.
  }

  void publish_loop() {
    QueuedSetpoint q;
    while (!stop.load(std::memory_order_acquire)) {
      (void)wake.try_acquire_for(std::chrono::milliseconds(100));
      while (queue.try_pop(q)) write_batch(q);
      if (repeat.exchange(false, std::memory_order_acq_rel) && history.size() > 0) {
        if (setpoint_writer->write(&batch)) LinkCounters::inc(counters.batches_repeated);
      }
    }
  }

  void write_batch(const QueuedSetpoint& q) {
    if (history.push(q.sp, q.write_time_ns)) {
      // A new session: retire the previous session's instance so the writer's
      // history does not grow by one instance per session.
      (void)setpoint_writer->unregister_instance(&batch, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
    }
    batch.machine_id(opts.machine_id);
    batch.session_id(history.session());
    batch.count(static_cast<std::uint8_t>(history.size()));
    for (std::size_t i = 0; i < history.size(); ++i) {
      std::int64_t wt = 0;
      const Setpoint& sp = history.at(i, &wt);
      to_wire(sp, wt, batch.history()[i]);
    }
    for (std::size_t i = history.size(); i < kHistoryMax; ++i) batch.history()[i] = telemill_idl::SetpointPoint{};
    if (setpoint_writer->write(&batch)) LinkCounters::inc(counters.setpoints_sent);
  }

  LinkOptions opts;
  LinkCounters counters;
  SetpointHistory history;            // publisher thread only
  telemill_idl::SetpointBatch batch;  // publisher thread only
  BoundedQueue<QueuedSetpoint, 256> queue;
  std::counting_semaphore<(1 << 30)> wake{0};
  std::atomic<bool> stop{false};
  std::atomic<bool> repeat{false};  // repeat_last_batch() was called

  // Listeners before the session: they outlive every entity.
  WriterWatch setpoint_watch, command_watch, hb_watch;
  StationReaders readers;
  PeerMonitor monitor;
  std::mutex command_mu;  // send_command may be called from several threads

  DomainSession session;
  EndpointTopics topics;
  WriterPtr setpoint_writer, command_writer, hb_writer;
  ReaderPtr status_reader, ack_reader, peer_hb_reader;
  std::thread publisher;
};

StationLink::StationLink(const LinkOptions& options, StationInbox& inbox)
    : impl_(std::make_unique<Impl>(options, inbox)) {}

StationLink::~StationLink() = default;

void StationLink::send_setpoint(const Setpoint& sp) noexcept {
  if (sp.machine_id != impl_->opts.machine_id) {
    LinkCounters::inc(impl_->counters.setpoints_refused_local);
    return;
  }
  if (!impl_->queue.try_push(QueuedSetpoint{sp, steady_ns()})) {
    LinkCounters::inc(impl_->counters.setpoints_dropped_local);
    return;
  }
  impl_->wake.release();
}

void StationLink::repeat_last_batch() noexcept {
  impl_->repeat.store(true, std::memory_order_release);
  impl_->wake.release();
}

void StationLink::send_command(const Command& cmd) noexcept {
  if (cmd.machine_id != impl_->opts.machine_id) {
    LinkCounters::inc(impl_->counters.commands_refused_local);
    spdlog::warn("link: command {} for machine {} refused by the link of machine {}", cmd.command_id, cmd.machine_id,
                 impl_->opts.machine_id);
    return;
  }
  std::lock_guard<std::mutex> lk(impl_->command_mu);
  if (impl_->command_watch.matched() == 0) {
    LinkCounters::inc(impl_->counters.commands_unmatched);
    spdlog::warn("link: command {} ({}) sent while no machine site {} is matched: it is lost", cmd.command_id,
                 to_string(cmd.type), impl_->opts.machine_id);
  }
  telemill_idl::CommandWire w;
  to_wire(cmd, w);
  if (impl_->command_writer->write(&w)) LinkCounters::inc(impl_->counters.commands_sent);
}

bool StationLink::peer_alive() const noexcept {
  return impl_->monitor.alive();
}

bool StationLink::wait_for_peer(std::chrono::nanoseconds timeout) const {
  return detail::wait_for_peer(impl_->monitor, impl_->command_watch, impl_->setpoint_watch, timeout);
}

std::uint64_t StationLink::controller_id() const noexcept {
  return telemill::controller_id(impl_->session.origin());
}

LinkQuality StationLink::link_quality() const {
  return impl_->monitor.quality();
}

LinkStats StationLink::stats() const noexcept {
  return impl_->counters.snapshot(impl_->topics.payloads_refused());
}

bool StationLink::has_impairment_layer() const noexcept {
  return impl_->session.impairment() != nullptr;
}

void StationLink::set_partitioned(bool on) noexcept {
  detail::set_partitioned(impl_->session, on);
}

ImpairmentStats StationLink::impairment_stats() const {
  return detail::impairment_stats(impl_->session);
}

RoundTripStats StationLink::round_trip() const {
  return impl_->monitor.round_trip();
}

}  // namespace telemill::link
