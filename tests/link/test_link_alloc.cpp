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
// Every variant is replaced, so that nothing allocated by one allocator is
// freed by another (ASan reports such a mismatch).
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (t_counting) g_allocs.fetch_add(1);
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (t_counting) g_allocs.fetch_add(1);
  const auto al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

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
