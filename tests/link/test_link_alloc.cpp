// The calls a control loop makes into the link (send_setpoint, publish_status,
// publish_ack) allocate nothing: global operator new is replaced and counts
// the allocations made by the calling thread while it is inside those calls.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <thread>

#include "telemill/link/machine_link.hpp"
#include "telemill/link/station_link.hpp"

namespace {
thread_local bool t_counting = false;
std::atomic<std::size_t> g_allocs{0};
int* volatile sink = nullptr;
}  // namespace

void* operator new(std::size_t n) {
  if (t_counting) g_allocs.fetch_add(1);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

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
  g_allocs = 0;
  t_counting = true;
  int* p = new int(3);
  sink = p;  // escapes, so the compiler cannot elide the allocation
  t_counting = false;
  delete sink;
  EXPECT_EQ(g_allocs.load(), 1u);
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
  g_allocs = 0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    sp.sequence = i;
    t_counting = true;
    link.send_setpoint(sp);
    t_counting = false;
    if (i % 64 == 0) std::this_thread::sleep_for(1ms);  // let the publisher drain
  }
  EXPECT_EQ(g_allocs.load(), 0u);
  std::this_thread::sleep_for(50ms);
  EXPECT_GT(link.stats().setpoints_sent, 1000u);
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
  g_allocs = 0;
  for (int i = 0; i < 500; ++i) {
    t_counting = true;
    link.publish_status(st);
    link.publish_ack(ack);
    t_counting = false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  EXPECT_EQ(g_allocs.load(), 0u);
}
