#pragma once
// The machine site's DDS edge, kept out of the libraries so that only this
// executable links Fast DDS: the link endpoint, a status sink that feeds
// both the link and the local logger, and the latency measurement.

#include <atomic>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "telemill/link/machine_link.hpp"

namespace telemill::machine_site {

// Feeds the servo loop's status and acks to a local sink and, once the link
// exists, to the link too. The link is attached after the app is built
// (the link needs the app's inbox, the app needs this sink).
class TeeStatusSink final : public StatusSink {
 public:
  explicit TeeStatusSink(StatusSink& local) : local_(local) {}
  void attach(StatusSink* remote) noexcept { remote_.store(remote, std::memory_order_release); }
  void publish_status(const MachineStatus& st) noexcept override {
    local_.publish_status(st);
    if (StatusSink* r = remote_.load(std::memory_order_acquire)) r->publish_status(st);
  }
  void publish_ack(const CommandAck& ack) noexcept override {
    local_.publish_ack(ack);
    if (StatusSink* r = remote_.load(std::memory_order_acquire)) r->publish_ack(ack);
  }

 private:
  StatusSink& local_;
  std::atomic<StatusSink*> remote_{nullptr};
};

// Write-to-receipt latency of every setpoint, on this host's monotonic clock
// (meaningful when both processes share a host, as in the demo and tests).
// Called from one DDS thread; read after the link is gone. Keeps every
// sample (exact percentiles); room for a day at 30 Hz is reserved up front,
// beyond it samples are counted but not kept.
class LatencyObserver final : public link::SetpointObserver {
 public:
  LatencyObserver() { latency_ns_.reserve(kCapacity); }
  void on_setpoint_receipt(const link::SetpointReceipt& r) noexcept override {
    if (latency_ns_.size() < kCapacity) {
      latency_ns_.push_back(r.rx_time_ns - r.write_time_ns);
    } else {
      ++not_kept_;
    }
    if (r.recovered) ++recovered_;
  }
  nlohmann::json json() const;

 private:
  static constexpr std::size_t kCapacity = 3'000'000;
  std::vector<std::int64_t> latency_ns_;
  std::uint64_t not_kept_{0};
  std::uint64_t recovered_{0};
};

// Passes everything on to the core's inbox and notes when the station was
// first seen lost, on this host's monotonic clock (for the fault tests'
// detection time; the demo's processes share the host).
class WatchedInbox final : public MachineInbox {
 public:
  explicit WatchedInbox(MachineInbox& next) : next_(next) {}
  void on_setpoint(const Setpoint& sp, MonoTime rx) noexcept override { next_.on_setpoint(sp, rx); }
  void on_command(const Command& cmd, MonoTime rx) noexcept override { next_.on_command(cmd, rx); }
  void on_peer_alive(bool alive, MonoTime at) noexcept override;
  void on_link_quality(const LinkQuality& q) noexcept override { next_.on_link_quality(q); }
  // CLOCK_MONOTONIC seconds of the first loss, or -1.
  double first_lost_mono_s() const noexcept;

 private:
  MachineInbox& next_;
  std::atomic<std::int64_t> first_lost_ns_{-1};
};

nlohmann::json link_stats_json(const link::LinkStats& s);

}  // namespace telemill::machine_site
