#include "telemill/link/impairment.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemill/link/parse.hpp"

namespace telemill::link {

namespace {

void bad(const std::string& field, const std::string& why) {
  throw std::invalid_argument("link impairment: " + field + " " + why);
}

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t rotl(std::uint64_t x, int k) {
  return (x << k) | (x >> (64 - k));
}

constexpr double kParetoShape = 1.5;

}  // namespace

bool ImpairmentConfig::active() const {
  return delay.count() > 0 || jitter.count() > 0 || loss > 0.0 || reorder > 0.0 ||
         (stall_after.count() >= 0 && stall_for.count() > 0);
}

void ImpairmentConfig::validate() const {
  if (delay.count() < 0) bad("delay", "must not be negative");
  if (jitter.count() < 0) bad("jitter", "must not be negative");
  if (jitter_max.count() < 0) bad("jitter_max", "must not be negative");
  if (!(loss >= 0.0 && loss < 1.0)) bad("loss", "must lie in [0, 1) (got " + std::to_string(loss) + ")");
  if (!(burst_len >= 1.0 && burst_len <= 1e6)) bad("burst", "mean burst length must lie in [1, 1e6]");
  if (loss > 0.0 && burst_len > 1.0 && burst_model == BurstModel::fixed &&
      std::abs(burst_len - std::round(burst_len)) > 1e-9) {
    bad("burst", "must be a whole number of packets with burst_model=fixed");
  }
  if (loss > 0.0 && burst_len > 1.0 && burst_model == BurstModel::fixed && loss >= burst_len / (burst_len + 1.0)) {
    bad("loss", "must be below burst/(burst+1) with burst_model=fixed (bursts are separated by a delivered packet)");
  }
  if (!(reorder >= 0.0 && reorder <= 1.0)) bad("reorder", "must lie in [0, 1]");
  if (reorder_delay.count() < 0) bad("reorder_delay", "must not be negative");
  if (stall_for.count() < 0) bad("stall_for", "must not be negative");
  if (max_queued_packets == 0) bad("queue", "must be at least 1 packet");
}

JitterDistribution parse_jitter_distribution(std::string_view t) {
  if (t == "normal") return JitterDistribution::normal;
  if (t == "uniform") return JitterDistribution::uniform;
  if (t == "exponential") return JitterDistribution::exponential;
  if (t == "pareto") return JitterDistribution::pareto;
  throw std::invalid_argument("link impairment: dist = '" + std::string(t) +
                              "': expected normal, uniform, exponential or pareto");
}

BurstModel parse_burst_model(std::string_view t) {
  if (t == "fixed") return BurstModel::fixed;
  if (t == "gilbert") return BurstModel::gilbert;
  throw std::invalid_argument("link impairment: burst_model = '" + std::string(t) + "': expected fixed or gilbert");
}

JitterOrder parse_jitter_order(std::string_view t) {
  if (t == "fifo") return JitterOrder::fifo;
  if (t == "free") return JitterOrder::free;
  throw std::invalid_argument("link impairment: order = '" + std::string(t) + "': expected fifo or free");
}

ImpairmentConfig parse_impairment_spec(std::string_view spec) {
  ImpairmentConfig c;
  std::size_t pos = 0;
  while (pos < spec.size()) {
    std::size_t end = spec.find(',', pos);
    if (end == std::string_view::npos) end = spec.size();
    const std::string_view item = spec.substr(pos, end - pos);
    pos = end + 1;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      throw std::invalid_argument("link impairment: '" + std::string(item) + "' is not key=value");
    }
    const std::string_view key = item.substr(0, eq);
    const std::string_view val = item.substr(eq + 1);
    const std::string k(key);
    if (key == "delay")
      c.delay = parse_duration(val, k);
    else if (key == "jitter")
      c.jitter = parse_duration(val, k);
    else if (key == "jitter_max")
      c.jitter_max = parse_duration(val, k);
    else if (key == "dist")
      c.jitter_dist = parse_jitter_distribution(val);
    else if (key == "order")
      c.order = parse_jitter_order(val);
    else if (key == "loss")
      c.loss = parse_probability(val, k);
    else if (key == "burst")
      c.burst_len = parse_number(val, k, 1.0, 1e6);
    else if (key == "burst_model")
      c.burst_model = parse_burst_model(val);
    else if (key == "reorder")
      c.reorder = parse_probability(val, k);
    else if (key == "reorder_delay")
      c.reorder_delay = parse_duration(val, k);
    else if (key == "stall_after")
      c.stall_after = parse_duration(val, k);
    else if (key == "stall_for")
      c.stall_for = parse_duration(val, k);
    else if (key == "seed")
      c.seed = static_cast<std::uint64_t>(parse_number(val, k, 0.0, 9.007199254740992e15));
    else if (key == "queue")
      c.max_queued_packets = static_cast<std::uint32_t>(parse_number(val, k, 1.0, 1e8));
    else if (key == "rt")
      c.realtime_worker = parse_number(val, k, 0.0, 1.0) != 0.0;
    else {
      throw std::invalid_argument("link impairment: unknown key '" + k +
                                  "' (known: delay, jitter, jitter_max, dist, order, loss, burst, "
                                  "burst_model, reorder, reorder_delay, stall_after, stall_for, seed, queue, rt)");
    }
  }
  if (c.stall_for.count() > 0 && c.stall_after.count() < 0) c.stall_after = Nanos{0};
  c.validate();
  return c;
}

std::string describe(const ImpairmentConfig& c) {
  static constexpr const char* dists[] = {"normal", "uniform", "exponential", "pareto"};
  std::string s = "delay=" + format_duration(c.delay);
  if (c.jitter.count() > 0) {
    s += ",jitter=" + format_duration(c.jitter) + ",dist=" + dists[static_cast<int>(c.jitter_dist)];
    s += c.order == JitterOrder::fifo ? ",order=fifo" : ",order=free";
  }
  if (c.loss > 0.0) {
    s += ",loss=" + std::to_string(c.loss * 100.0) + "%";
    if (c.burst_len > 1.0) {
      s += ",burst=" + std::to_string(c.burst_len);
      s += c.burst_model == BurstModel::fixed ? ",burst_model=fixed" : ",burst_model=gilbert";
    }
  }
  if (c.reorder > 0.0)
    s += ",reorder=" + std::to_string(c.reorder) + ",reorder_delay=" + format_duration(c.reorder_delay);
  if (c.stall_for.count() > 0)
    s += ",stall_after=" + format_duration(c.stall_after) + ",stall_for=" + format_duration(c.stall_for);
  s += ",seed=" + std::to_string(c.seed);
  return s;
}

// ---- Rng ----

Rng::Rng(std::uint64_t seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(x);
}

std::uint64_t Rng::next_u64() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform01() {
  return static_cast<double>(next_u64() >> 11) * 0x1.0p-53;
}

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = uniform01();
  while (u1 <= 0.0) u1 = uniform01();
  const double u2 = uniform01();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return r * std::cos(a);
}

// ---- ImpairmentModel ----

ImpairmentModel::ImpairmentModel(const ImpairmentConfig& c, MonoTime start) : cfg_(c), start_(start), rng_(c.seed) {
  cfg_.validate();
  cap_ns_ = cfg_.jitter_max.count() > 0 ? cfg_.jitter_max.count() : 10 * cfg_.jitter.count();
  const double f = cfg_.loss;
  const double k = cfg_.burst_len;
  // fixed bursts: after a burst of k the next packet always passes (so bursts
  // never merge into longer runs), then a new burst starts with probability q
  // at each packet. The lost fraction is k / (k + 1 + (1 - q) / q) = f, so
  // q = f / (k (1 - f)).
  burst_start_p_ = f > 0.0 ? f / (k * (1.0 - f)) : 0.0;
  // Gilbert-Elliott with a lossless good state and an all-loss bad state:
  // mean bad run 1/p_bg = k, stationary bad fraction p_gb / (p_gb + p_bg) = f.
  p_bad_to_good_ = 1.0 / k;
  p_good_to_bad_ = f > 0.0 ? f * p_bad_to_good_ / (1.0 - f) : 0.0;
}

bool ImpairmentModel::lost_by_loss_model(PacketFate::Why& why) {
  if (cfg_.loss <= 0.0) return false;
  if (cfg_.burst_len <= 1.0) {
    why = PacketFate::Why::random;
    return rng_.uniform01() < cfg_.loss;
  }
  why = PacketFate::Why::burst;
  if (cfg_.burst_model == BurstModel::fixed) {
    const double u = rng_.uniform01();
    if (burst_left_ > 0) {
      --burst_left_;
      if (burst_left_ == 0) gap_after_burst_ = true;
      return true;
    }
    if (gap_after_burst_) {
      gap_after_burst_ = false;
      return false;
    }
    if (u < burst_start_p_) {
      burst_left_ = static_cast<std::uint32_t>(std::llround(cfg_.burst_len)) - 1;
      gap_after_burst_ = burst_left_ == 0;
      return true;
    }
    return false;
  }
  const double u = rng_.uniform01();
  bad_ = bad_ ? !(u < p_bad_to_good_) : (u < p_good_to_bad_);
  return bad_;
}

std::int64_t ImpairmentModel::extra_delay_ns() {
  const double j = static_cast<double>(cfg_.jitter.count());
  if (j <= 0.0) return 0;
  double x = 0.0;
  switch (cfg_.jitter_dist) {
    case JitterDistribution::normal: x = j * rng_.normal(); break;
    case JitterDistribution::uniform: x = j * (2.0 * rng_.uniform01() - 1.0); break;
    case JitterDistribution::exponential: x = -j * std::log(1.0 - rng_.uniform01()); break;
    case JitterDistribution::pareto: {
      // Pareto(x_m, a) - x_m has mean x_m / (a - 1); choose x_m so that mean is j.
      const double xm = j * (kParetoShape - 1.0);
      x = xm / std::pow(1.0 - rng_.uniform01(), 1.0 / kParetoShape) - xm;
      break;
    }
  }
  const double cap = static_cast<double>(cap_ns_);
  x = std::clamp(x, -cap, cap);
  return static_cast<std::int64_t>(std::llround(x));
}

PacketFate ImpairmentModel::next(MonoTime now) {
  PacketFate fate;
  // Every draw happens for every packet, in the same order, so that one
  // packet's fate never shifts the random stream of the next.
  PacketFate::Why why = PacketFate::Why::none;
  const bool lost = lost_by_loss_model(why);
  const std::int64_t extra = extra_delay_ns();
  const bool held = cfg_.reorder > 0.0 && rng_.uniform01() < cfg_.reorder;

  const std::int64_t since_start = (now - start_).count();
  if (cfg_.stall_after.count() >= 0 && since_start >= cfg_.stall_after.count() &&
      since_start < cfg_.stall_after.count() + cfg_.stall_for.count()) {
    fate.drop = true;
    fate.why = PacketFate::Why::stall;
    return fate;
  }
  if (lost) {
    fate.drop = true;
    fate.why = why;
    return fate;
  }
  const std::int64_t delay_ns = std::max<std::int64_t>(0, cfg_.delay.count() + extra);
  MonoTime due = now + Nanos{delay_ns};
  if (cfg_.order == JitterOrder::fifo && due < last_due_) due = last_due_;
  if (held) {
    // Held packets do not move the FIFO horizon: later packets overtake them.
    fate.reordered = true;
    fate.due = due + cfg_.reorder_delay;
    return fate;
  }
  last_due_ = due;
  fate.due = due;
  return fate;
}

}  // namespace telemill::link
