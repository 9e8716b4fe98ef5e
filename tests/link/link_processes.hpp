#pragma once
// What the tests between real processes share: the peer helper process, link
// options on a test domain, and inboxes that record what arrives and check the
// inbox contract as they go.

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "telemill/link/link_options.hpp"
#include "telemill/link/station_link.hpp"
#include "test_support.hpp"

namespace telemill::link::test {

using namespace std::chrono_literals;

inline std::unique_ptr<Child> spawn_peer(const std::string& role, int domain, std::vector<std::string> extra = {}) {
  // The unsecured library default on this side, so the peer is told --insecure.
  std::vector<std::string> args{TELEMILL_LINK_PEER, "--role", role, "--domain", std::to_string(domain), "--insecure"};
  args.insert(args.end(), extra.begin(), extra.end());
  return std::make_unique<Child>(args);
}

inline LinkOptions options(int domain, std::uint32_t machine_id = 1) {
  LinkOptions o;
  o.domain_id = domain;
  o.machine_id = machine_id;
  return o;
}

inline bool valid(const Setpoint& sp) {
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

inline void stream(StationLink& link, std::uint32_t machine_id, std::uint64_t session, std::uint64_t count) {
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

inline void expect_in_order(const std::vector<Setpoint>& v, std::uint64_t count, std::uint64_t session) {
  ASSERT_EQ(v.size(), count);
  for (std::uint64_t i = 0; i < count; ++i) {
    ASSERT_EQ(v[i].sequence, i);
    ASSERT_EQ(v[i].session_id, session);
  }
}

}  // namespace telemill::link::test
