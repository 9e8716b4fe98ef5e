// The calls a control loop makes into the link (send_setpoint, publish_status,
// publish_ack) allocate nothing: global operator new is replaced and counts
// the allocations made by the calling thread while it is inside those calls.

#include <gtest/gtest.h>

#include <thread>

#include "alloc_counter.hpp"
#include "telemill/link/machine_link.hpp"
#include "telemill/link/station_link.hpp"

namespace {
int* volatile sink = nullptr;  // an escape, so the compiler cannot elide an allocation
}  // namespace

using namespace telemill;
using namespace telemill::link;
using namespace std::chrono_literals;

namespace {
struct NullStation final : StationInbox {
  void on_status(const MachineStatus&, MonoTime) noexcept override {}
  void on_ack(const CommandAck&, MonoTime) noexcept override {}
  void on_peer_alive(bool, MonoTime) noexcept override {}
};
struct NullMachine final : MachineInbox {
  void on_setpoint(const Setpoint&, MonoTime) noexcept override {}
  void on_command(const Command&, MonoTime) noexcept override {}
  void on_peer_alive(bool, MonoTime) noexcept override {}
};
}  // namespace

TEST(LinkAlloc, CountingWorks) {
  std::uint64_t during = 0;
  const std::uint64_t at = telemill::test::thread_allocations();
  int* p = new int(3);
  sink = p;  // escapes, so the compiler cannot elide the allocation
  during += telemill::test::thread_allocations() - at;
  delete sink;
  EXPECT_EQ(during, 1u);
}

TEST(LinkAlloc, SendSetpointAllocatesNothing) {
  NullStation inbox;
  LinkOptions o;
  o.domain_id = 121;
  StationLink link(o, inbox);
  Setpoint sp;
  sp.machine_id = 1;
  sp.session_id = 1;
  sp.period_ns = 1'000'000;
  std::uint64_t during = 0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    sp.sequence = i;
    const std::uint64_t at = telemill::test::thread_allocations();
    link.send_setpoint(sp);
    during += telemill::test::thread_allocations() - at;
    if (i % 64 == 0) std::this_thread::sleep_for(1ms);  // let the publisher drain
  }
  EXPECT_EQ(during, 0u);
  std::this_thread::sleep_for(300ms);
  // Every setpoint was either written or counted as dropped at the hand-off.
  const LinkStats s = link.stats();
  EXPECT_GT(s.setpoints_sent, 0u);
  EXPECT_EQ(s.setpoints_sent + s.setpoints_dropped_local, 2000u);
}

TEST(LinkAlloc, PublishStatusAndAckAllocateNothing) {
  NullMachine inbox;
  LinkOptions o;
  o.domain_id = 122;
  MachineLink link(o, inbox);
  MachineStatus st;
  st.machine_id = 1;
  CommandAck ack;
  ack.machine_id = 1;
  std::uint64_t during = 0;
  for (int i = 0; i < 500; ++i) {
    const std::uint64_t at = telemill::test::thread_allocations();
    link.publish_status(st);
    link.publish_ack(ack);
    during += telemill::test::thread_allocations() - at;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  EXPECT_EQ(during, 0u);
}
