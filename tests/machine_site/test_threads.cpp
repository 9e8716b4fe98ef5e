// The machine site's threads as the binary runs them: the servo loop in real
// time on its own thread, a transport thread delivering commands and a
// setpoint stream into the inbox, and a publisher thread draining status and
// acknowledgements from the queued sink. Labelled "concurrency": the tsan
// preset runs it under ThreadSanitizer, where a data race fails the test.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "support.hpp"
#include "telemill/machine_site/queued_sink.hpp"

namespace telemill::machine_site::test {
namespace {

// What the publisher thread saw, for the transport thread to wait on.
struct Seen {
  std::mutex mu;
  std::condition_variable cv;
  MachineStatus last{};
  std::uint64_t statuses{0};
  std::uint64_t acks_accepted{0};
  std::uint64_t acks{0};

  template <class Pred>
  bool wait(std::chrono::seconds timeout, Pred p) {
    std::unique_lock<std::mutex> lk(mu);
    return cv.wait_for(lk, timeout, [&] { return p(*this); });
  }
};

TEST(MachineThreads, ServoTransportAndPublisherInRealTime) {
  const MachineProfile p = sherline();
  SteadyClock clock;
  QueuedStatusSink sink;
  MachineSiteApp app(p, CoreConfig{}, make_backend("sim", drive_for(p), clock.now()), sink, clock);

  std::atomic<bool> stop_servo{false}, stop_publisher{false};
  std::thread servo([&] { app.run_until(stop_servo); });
  Seen seen;
  std::thread publisher([&] {
    MachineStatus st;
    CommandAck ack;
    while (!stop_publisher.load(std::memory_order_acquire)) {
      bool any = false;
      while (sink.pop_status(st)) {
        std::lock_guard<std::mutex> lk(seen.mu);
        seen.last = st;
        ++seen.statuses;
        any = true;
      }
      while (sink.pop_ack(ack)) {
        std::lock_guard<std::mutex> lk(seen.mu);
        ++seen.acks;
        if (ack.accepted) ++seen.acks_accepted;
        any = true;
      }
      if (any) {
        seen.cv.notify_all();
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
  });

  // This thread is the transport: commands, then the stream at its cadence.
  const MachinePoint start(20.0, 10.0, 10.0);
  Command c;
  c.machine_id = 1;
  c.command_id = 1;
  c.type = CommandType::enable;
  app.inbox().on_command(c, clock.now());
  c.command_id = 2;
  c.type = CommandType::home;
  c.p_M = start;
  app.inbox().on_command(c, clock.now());
  const bool homed = seen.wait(std::chrono::seconds(10), [](const Seen& s) { return s.acks >= 2; });
  std::mt19937_64 rng(11);
  const auto sps = feasible_stream(spec_from(p, 1.5), start, rng, 0);
  if (homed) {
    auto next = std::chrono::steady_clock::now();
    for (const Setpoint& sp : sps) {
      app.inbox().on_setpoint(sp, clock.now());
      next += std::chrono::nanoseconds(sp.period_ns);
      std::this_thread::sleep_until(next);
    }
  }
  const bool played = homed && seen.wait(std::chrono::seconds(20),
                                         [&](const Seen& s) { return s.last.counters.executed >= sps.size(); });
  stop_servo.store(true, std::memory_order_release);
  servo.join();
  stop_publisher.store(true, std::memory_order_release);
  publisher.join();

  // Both threads are joined: the core is read here without racing them.
  EXPECT_TRUE(homed) << "no acknowledgement of enable and home";
  EXPECT_TRUE(played) << "the stream was not executed in time";
  EXPECT_EQ(seen.acks_accepted, 2u);
  const MachineStatus& st = app.core().status();
  EXPECT_EQ(st.counters.received, sps.size());
  EXPECT_EQ(st.counters.executed, sps.size());
  EXPECT_EQ(st.counters.rejected_total, 0u);
  EXPECT_EQ(st.counters.inbox_overflow, 0u);
  EXPECT_EQ(st.counters.steps_lost, 0u);
  EXPECT_EQ(sink.dropped(), 0u);
  EXPECT_GT(seen.statuses, 0u);
  EXPECT_GT(app.loop_stats().cycles, 0u);
}

}  // namespace
}  // namespace telemill::machine_site::test
