// The heartbeat: this side's writer thread, the peer's writers watched one by
// one, the ping echo and the link's measured quality (PeerMonitor).
#include <algorithm>
#include <random>

#include "dds_support.hpp"

namespace telemill::link::detail {

using eprosima::fastrtps::types::ReturnCode_t;

namespace {
std::uint64_t random_incarnation() {
  std::random_device rd;
  std::uint64_t v = 0;
  while (v == 0) v = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  return v;
}
}  // namespace

PeerMonitor::PeerMonitor(std::uint32_t machine_id, std::chrono::nanoseconds period, std::chrono::nanoseconds min_lease,
                         LinkCounters& counters, Report report, bool single_peer, QualityReport quality,
                         LostReport lost)
    : machine_id_(machine_id),
      period_(period),
      incarnation_(random_incarnation()),
      counters_(counters),
      report_(std::move(report)),
      single_peer_(single_peer),
      quality_report_(std::move(quality)),
      lost_report_(std::move(lost)),
      min_lease_ns_(min_lease.count()),
      max_lease_ns_(min_lease.count()) {}

void PeerMonitor::set_max_lease(std::chrono::nanoseconds lease) noexcept {
  std::lock_guard<std::mutex> lk(mu_);
  max_lease_ns_ = lease.count();
}

LinkQuality PeerMonitor::quality() const {
  std::lock_guard<std::mutex> lk(mu_);
  // The worst of the live writers: what a playout latency must cover.
  LinkQuality worst;
  for (const PeerWriter& p : peers_) {
    if (!p.used || !p.alive) continue;
    const LinkQuality q = p.estimator.quality();
    worst.delay_spread_ns = std::max(worst.delay_spread_ns, q.delay_spread_ns);
    worst.max_gap_ns = std::max(worst.max_gap_ns, q.max_gap_ns);
    worst.stale_after_ns = std::max(worst.stale_after_ns, q.stale_after_ns);
    worst.heartbeats = std::max(worst.heartbeats, q.heartbeats);
  }
  return worst;
}

PeerMonitor::PeerWriter& PeerMonitor::writer_slot(const Origin& w) noexcept {
  PeerWriter* free_slot = nullptr;
  PeerWriter* oldest = &peers_[0];
  for (PeerWriter& p : peers_) {
    if (p.used && p.writer == w) return p;
    if (!p.used && free_slot == nullptr) free_slot = &p;
    if (!p.alive && (oldest->alive || p.last_rx_ns < oldest->last_rx_ns)) oldest = &p;
  }
  PeerWriter& p = free_slot != nullptr ? *free_slot : *oldest;
  p = PeerWriter{};
  p.used = true;
  p.writer = w;
  p.estimator = LinkQualityEstimator(min_lease_ns_, max_lease_ns_);
  return p;
}

void PeerMonitor::lose(PeerWriter& p, std::int64_t now_ns) {
  if (!p.alive) return;
  p.alive = false;
  Origin participant = p.writer;
  for (std::size_t i = 12; i < 16; ++i) participant.guid[i] = 0;
  if (lost_report_) lost_report_(participant, MonoTime{now_ns});
  bool others = false;
  for (const PeerWriter& q : peers_) others = others || (q.used && q.alive);
  if (single_peer_ && others && alive_.load(std::memory_order_relaxed)) {
    // The one peer there is came back as another writer before the old one
    // went: it restarted. Say so.
    LinkCounters::inc(counters_.peer_restarts);
    set_alive(false);
  }
}

void PeerMonitor::update_alive() {
  bool any = false;
  for (const PeerWriter& p : peers_) any = any || (p.used && p.alive);
  set_alive(alive_writers_ > 0 && any);
}

PeerMonitor::~PeerMonitor() {
  stop();
}

void PeerMonitor::start() {
  thread_ = std::thread([this] { run(); });
}

void PeerMonitor::stop() noexcept {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PeerMonitor::run() {
  telemill_idl::Heartbeat hb;
  hb.machine_id(machine_id_);
  hb.incarnation(incarnation_);
  std::uint64_t counter = 0;
  auto next = std::chrono::steady_clock::now();
  auto next_quality = next;
  std::unique_lock<std::mutex> lk(mu_);
  while (!stop_) {
    const std::int64_t echo_sent = peer_sent_ns_;
    const std::int64_t echo_rx = peer_rx_ns_;
    lk.unlock();
    hb.counter(++counter);
    const std::int64_t now = steady_ns();
    hb.sent_time_ns(now);
    hb.echo_sent_time_ns(echo_sent);
    hb.echo_held_ns(echo_sent != 0 ? now - echo_rx : 0);
    if (writer_ != nullptr && writer_->write(&hb)) LinkCounters::inc(counters_.heartbeats_sent);
    next += period_;
    lk.lock();
    // A writer's heartbeats stopped for longer than this link's own gaps
    // explain: lost, before the DDS lease (the hard bound) would say so.
    const std::int64_t now_ns = steady_ns();
    for (PeerWriter& p : peers_) {
      if (p.used && p.alive && p.estimator.stale(now_ns)) {
        LinkCounters::inc(counters_.peer_stale);
        lose(p, now_ns);
      }
    }
    update_alive();
    if (quality_report_ && std::chrono::steady_clock::now() >= next_quality) {
      // Often enough that a stream opening in the link's first seconds
      // already finds its measure.
      next_quality += std::chrono::milliseconds(250);
      lk.unlock();
      const LinkQuality q = quality();
      quality_report_(q);
      lk.lock();
    }
    cv_.wait_until(lk, next, [this] { return stop_; });
  }
}

void PeerMonitor::set_alive(bool alive) {
  if (alive_.load(std::memory_order_relaxed) == alive) return;
  alive_.store(alive, std::memory_order_release);
  if (!alive) LinkCounters::inc(counters_.peer_lost);
  cv_.notify_all();
  report_(alive, MonoTime{steady_ns()});
}

bool PeerMonitor::wait_alive(std::chrono::nanoseconds timeout) const {
  std::unique_lock<std::mutex> lk(mu_);
  return cv_.wait_for(lk, timeout, [this] { return alive_.load(std::memory_order_acquire); });
}

RoundTripStats PeerMonitor::round_trip() const {
  std::vector<std::int64_t> v;
  RoundTripStats r;
  {
    std::lock_guard<std::mutex> lk(mu_);
    r.count = round_trip_count_;
    v.assign(round_trips_ns_.begin(), round_trips_ns_.begin() + static_cast<std::ptrdiff_t>(std::min<std::uint64_t>(
                                                                    round_trip_count_, kRoundTrips)));
  }
  if (v.empty()) return r;
  std::sort(v.begin(), v.end());
  auto ms = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-6; };
  auto pct = [&](double q) { return ms(v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)]); };
  r.p50_ms = pct(0.50);
  r.p99_ms = pct(0.99);
  r.min_ms = ms(v.front());
  r.max_ms = ms(v.back());
  return r;
}

std::int64_t PeerMonitor::recent_round_trip_ns() const noexcept {
  std::array<std::int64_t, kRecentRoundTrips> v{};
  std::size_t n = 0;
  {
    std::lock_guard<std::mutex> lk(mu_);
    n = static_cast<std::size_t>(std::min<std::uint64_t>(round_trip_count_, kRecentRoundTrips));
    for (std::size_t i = 0; i < n; ++i) v[i] = round_trips_ns_[(round_trip_count_ - 1 - i) % kRoundTrips];
  }
  if (n == 0) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   v.begin() + static_cast<std::ptrdiff_t>(n));
  return v[n / 2];
}

void PeerMonitor::on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& s) {
  std::lock_guard<std::mutex> lk(mu_);
  alive_writers_ = s.alive_count;
  if (s.alive_count_change < 0) {
    // The DDS lease ran out for this writer (the hard bound).
    Origin w;
    for (std::size_t i = 0; i < 16; ++i) w.guid[i] = s.last_publication_handle.value[i];
    for (PeerWriter& p : peers_) {
      if (p.used && p.writer == w) lose(p, steady_ns());
    }
  }
  update_alive();
}

void PeerMonitor::on_data_available(dds::DataReader* reader) {
  telemill_idl::Heartbeat hb;
  dds::SampleInfo info;
  while (reader->take_next_sample(&hb, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (hb.machine_id() != machine_id_) {
      LinkCounters::inc(counters_.samples_wrong_machine);
      continue;
    }
    LinkCounters::inc(counters_.heartbeats_received);
    const std::int64_t rx_ns = steady_ns();
    Origin w;
    const auto& g = info.sample_identity.writer_guid();
    for (std::size_t i = 0; i < 12; ++i) w.guid[i] = g.guidPrefix.value[i];
    for (std::size_t i = 0; i < 4; ++i) w.guid[12 + i] = g.entityId.value[i];
    std::lock_guard<std::mutex> lk(mu_);
    peer_sent_ns_ = hb.sent_time_ns();
    peer_rx_ns_ = rx_ns;
    // The echo is this side's own stamp: a value from the future or a
    // holding time longer than the whole trip is not ours (a restarted
    // process, a foreign writer) and is not counted.
    if (hb.echo_sent_time_ns() > 0 && hb.echo_held_ns() >= 0) {
      const std::int64_t rtt = rx_ns - hb.echo_sent_time_ns() - hb.echo_held_ns();
      if (hb.echo_sent_time_ns() <= rx_ns && rtt >= 0) {
        round_trips_ns_[round_trip_count_ % kRoundTrips] = rtt;
        ++round_trip_count_;
      }
    }
    PeerWriter& p = writer_slot(w);
    if (p.incarnation != 0 && hb.incarnation() != p.incarnation) {
      // Another process behind the same writer id: a restart, said as one.
      LinkCounters::inc(counters_.peer_restarts);
      lose(p, rx_ns);
      set_alive(false);
      p.estimator.restart();
    }
    p.incarnation = hb.incarnation();
    p.last_rx_ns = rx_ns;
    p.estimator.note(rx_ns, hb.sent_time_ns());
    p.alive = true;
    if (alive_writers_ > 0) set_alive(true);
  }
}

}  // namespace telemill::link::detail
