#pragma once
// What an impaired link does to each packet: pure, seeded, deterministic.
// No DDS, no threads, no clock of its own: the transport (impaired_transport)
// asks this model for each received packet's fate and carries it out.

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

#include "telemill/core/clock.hpp"

namespace telemill::link {

enum class JitterDistribution : std::uint8_t {
  normal,       // N(0, jitter), clipped to +-jitter_max
  uniform,      // U(-jitter, +jitter)
  exponential,  // Exp with mean jitter, only ever adds delay
  pareto,       // Pareto (shape 1.5) tail with mean jitter, only ever adds delay
};

enum class BurstModel : std::uint8_t {
  fixed,    // each loss event drops exactly burst_len consecutive packets; events never touch
  gilbert,  // Gilbert-Elliott: geometric bursts with mean burst_len
};

enum class JitterOrder : std::uint8_t {
  fifo,  // a packet never overtakes an earlier one (a queueing link); jitter only stretches
  free,  // each packet's delay is independent, so jitter reorders
};

struct ImpairmentConfig {
  Nanos delay{0};   // one-way base delay
  Nanos jitter{0};  // spread (std dev, half-width or mean, by distribution)
  JitterDistribution jitter_dist{JitterDistribution::normal};
  Nanos jitter_max{0};  // cap on |extra delay|; 0 = 10 x jitter
  JitterOrder order{JitterOrder::fifo};
  double loss{0.0};       // long-run fraction of packets lost, [0, 1)
  double burst_len{1.0};  // mean packets per loss event (1 = independent losses)
  BurstModel burst_model{BurstModel::fixed};
  double reorder{0.0};  // probability that a packet is held back by reorder_delay
  Nanos reorder_delay{Nanos{5'000'000}};
  Nanos stall_after{Nanos{-1}};  // a whole-link stall (everything dropped) from this time...
  Nanos stall_for{0};            // ...for this long, times since the layer started; -1 = none
  std::uint64_t seed{1};
  std::uint32_t max_queued_packets{200'000};  // beyond this, packets are dropped and counted
  bool realtime_worker{true};                 // try SCHED_FIFO 1 for the delivery worker (falls back quietly)

  // True when any setting changes a packet's fate.
  bool active() const;
  // Throws std::invalid_argument naming the bad field.
  void validate() const;
};

// "delay=250ms,jitter=125ms,dist=normal,loss=5%,burst=5,burst_model=fixed,
//  order=fifo,reorder=1%,reorder_delay=20ms,jitter_max=1s,stall_after=10s,
//  stall_for=3s,seed=7,queue=200000". Unknown keys and bad values throw,
// naming them. An empty string is a clean link.
ImpairmentConfig parse_impairment_spec(std::string_view spec);
JitterDistribution parse_jitter_distribution(std::string_view text);
BurstModel parse_burst_model(std::string_view text);
JitterOrder parse_jitter_order(std::string_view text);
std::string describe(const ImpairmentConfig& c);

// What the impairment layer did, since it started.
struct ImpairmentStats {
  std::uint64_t packets_in{0};
  std::uint64_t delivered{0};
  std::uint64_t dropped_random{0};
  std::uint64_t dropped_burst{0};
  std::uint64_t dropped_stall{0};
  std::uint64_t dropped_partition{0};
  std::uint64_t dropped_overflow{0};
  std::uint64_t dropped_after_stop{0};
  std::uint64_t reordered{0};
  std::uint64_t max_queued{0};
  // How late the worker handed queued packets on, against their due time.
  std::uint64_t late_over_100us{0};
  std::uint64_t late_over_1ms{0};
  std::int64_t max_late_ns{0};
};

struct PacketFate {
  bool drop{false};
  bool reordered{false};  // held back by reorder_delay
  enum class Why : std::uint8_t { none, random, burst, stall } why{Why::none};
  MonoTime due{};  // when to deliver (not meaningful when dropped)
};

// Small, portable PRNG (splitmix64 seeding + xoshiro256**): the same seed gives
// the same fates with any compiler or standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  std::uint64_t next_u64();
  double uniform01();  // [0, 1)
  double normal();     // standard normal (Box-Muller)

 private:
  std::uint64_t s_[4];
  bool has_spare_{false};
  double spare_{0.0};
};

class ImpairmentModel {
 public:
  // Validates c (throws on a bad one). `start` is when the stall clock starts.
  ImpairmentModel(const ImpairmentConfig& c, MonoTime start);

  // The fate of the next packet, received at `now`. Packets must be presented
  // in the order they arrived; the same seed and arrival times give the same fates.
  PacketFate next(MonoTime now);

  const ImpairmentConfig& config() const { return cfg_; }

 private:
  bool lost_by_loss_model(PacketFate::Why& why);
  std::int64_t extra_delay_ns();

  ImpairmentConfig cfg_;
  MonoTime start_;
  Rng rng_;
  std::int64_t cap_ns_{0};
  double burst_start_p_{0.0};  // fixed: probability a burst starts at a good packet
  double p_good_to_bad_{0.0};  // gilbert
  double p_bad_to_good_{1.0};
  bool bad_{false};
  std::uint32_t burst_left_{0};
  bool gap_after_burst_{false};
  MonoTime last_due_{MonoTime{INT64_MIN}};
};

}  // namespace telemill::link
