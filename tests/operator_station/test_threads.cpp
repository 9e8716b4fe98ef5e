// What the station shares between threads: the seqlock and the SPSC ring,
// the periodic threads, the recorder's writer, and the whole station in real
// time. Labelled "concurrency": the tsan preset runs these under
// ThreadSanitizer, where a data race fails the test.

#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <string>
#include <thread>

#include "run_setup.hpp"
#include "telemill/core/clock.hpp"
#include "telemill/core/spsc_ring.hpp"
#include "telemill/operator_station/realtime.hpp"
#include "telemill/operator_station/recorder.hpp"
#include "telemill/operator_station/seqlock.hpp"

namespace telemill {
namespace {

const std::string kTmp = TELEMILL_OS_TEST_TMP;

struct Payload {
  std::uint64_t a{0}, b{0}, c{0}, d{0}, e{0};
};

// A reader never sees a torn payload while a writer keeps storing.
TEST(Seqlock, ReaderNeverSeesTornWrites) {
  Seqlock<Payload> s;
  std::atomic<bool> stop{false};
  std::thread w([&] {
    for (std::uint64_t i = 1; !stop.load(); ++i) s.store(Payload{i, i, i, i, i});
  });
  std::uint64_t torn = 0, reads = 0, last = 0, backwards = 0;
  for (int k = 0; k < 200000; ++k) {
    Payload p;
    if (!s.try_load(p, 1000)) continue;
    ++reads;
    if (p.a != p.b || p.b != p.c || p.c != p.d || p.d != p.e) ++torn;
    if (p.a < last) ++backwards;
    last = p.a;
  }
  stop = true;
  w.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_GT(reads, 1000u);
}

TEST(SpscRing, DeliversEverythingInOrderAcrossThreads) {
  SpscRing<std::uint64_t> r(1024);
  EXPECT_EQ(r.capacity(), 1024u);
  constexpr std::uint64_t kN = 500000;
  std::thread prod([&] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      while (!r.try_push(i)) std::this_thread::yield();
    }
  });
  std::uint64_t expect = 0, bad = 0, v = 0;
  while (expect < kN) {
    if (r.try_pop(v)) {
      if (v != expect) ++bad;
      ++expect;
    }
  }
  prod.join();
  EXPECT_EQ(bad, 0u);
}

TEST(SpscRing, FullRingRefusesAndCapacityRoundsUp) {
  SpscRing<int> r(5);
  EXPECT_EQ(r.capacity(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(r.try_push(i));
  EXPECT_FALSE(r.try_push(99));
  int v = -1;
  EXPECT_TRUE(r.try_pop(v));
  EXPECT_EQ(v, 0);
  EXPECT_TRUE(r.try_push(8));
  EXPECT_THROW(SpscRing<int>(0), std::invalid_argument);
}

// The body runs on the loop's own thread and hands each count to the main
// thread through a seqlock; the plain counter it keeps is read after stop(),
// whose join is what makes that read safe.
TEST(PeriodicThread, BodyRunsOnItsThreadAndStopJoinsIt) {
  SteadyClock clock;
  Seqlock<std::uint64_t> published;
  std::uint64_t calls = 0;  // loop thread only, until stop()
  std::atomic<bool> on_main{false};
  const auto main_id = std::this_thread::get_id();
  PeriodicThread loop("test", clock, 2000.0, 0, [&](MonoTime, std::int64_t, std::int64_t) -> std::int64_t {
    if (std::this_thread::get_id() == main_id) on_main.store(true);
    published.store(++calls);
    return 0;
  });
  loop.start();
  std::uint64_t seen = 0;
  while (seen < 50) seen = published.load();  // the reader side, while it runs
  loop.stop();
  EXPECT_FALSE(on_main.load());
  EXPECT_TRUE(loop.rt_attempted());
  EXPECT_EQ(loop.rt_warning(), "");  // priority 0: no real-time request made
  EXPECT_GE(calls, 50u);
  EXPECT_EQ(loop.timing().iterations, calls);
  EXPECT_EQ(published.load(), calls);
  EXPECT_EQ(published.version(), calls + 1);  // the constructor's store, then one per call
  const std::uint64_t after_stop = calls;
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(published.load(), after_stop) << "no iteration after stop()";
}

// Two loops as the station runs them: a fast one publishing into a seqlock
// that a slower catch-up loop reads, and the other way round.
TEST(PeriodicThread, TwoLoopsExchangeThroughSeqlocks) {
  struct Sample {
    std::uint64_t n{0};
    double x{0.0}, y{0.0}, z{0.0};
  };
  SteadyClock clock;
  Seqlock<Sample> fast_out, slow_out;
  std::uint64_t fast_calls = 0, slow_calls = 0, torn = 0;
  PeriodicThread fast("fast", clock, 1000.0, 0, [&](MonoTime, std::int64_t, std::int64_t) -> std::int64_t {
    Sample s;
    if (slow_out.try_load(s) && (s.x != s.y || s.y != s.z)) ++torn;
    ++fast_calls;
    fast_out.store({fast_calls, 1.0 * static_cast<double>(fast_calls), 1.0 * static_cast<double>(fast_calls),
                    1.0 * static_cast<double>(fast_calls)});
    return 0;
  });
  PeriodicThread slow(
      "slow", clock, 100.0, 0,
      [&](MonoTime, std::int64_t, std::int64_t) -> std::int64_t {
        Sample s;
        if (fast_out.try_load(s) && (s.x != s.y || s.y != s.z)) ++torn;
        ++slow_calls;
        slow_out.store({slow_calls, 2.0 * static_cast<double>(slow_calls), 2.0 * static_cast<double>(slow_calls),
                        2.0 * static_cast<double>(slow_calls)});
        return 0;
      },
      /*catch_up=*/true);
  fast.start();
  slow.start();
  while (slow_out.load().n < 10) std::this_thread::yield();
  fast.stop();
  slow.stop();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(fast.timing().iterations, fast_calls);
  EXPECT_EQ(slow.timing().iterations, slow_calls);
  EXPECT_EQ(fast_out.load().n, fast_calls);
  EXPECT_GE(slow_calls, 10u);
}

// Two producers (as the haptic and analysis loops) push while the writer
// thread drains to the files; a producer that finds its ring full retries
// here so that every record must arrive, in order.
TEST(Recorder, WriterThreadDrainsBothRingsWhileTheyFill) {
  const std::filesystem::path dir = kTmp + "/rec_threads";
  constexpr std::int64_t kHaptic = 20000, kAnalysis = 2000;
  std::uint64_t full_h = 0, full_a = 0;
  {
    Recorder rec(dir, 256, 64);  // small rings: the writer must keep up
    rec.start_writer();
    std::thread haptic([&] {
      for (std::int64_t i = 0; i < kHaptic; ++i) {
        HapticRecord r;
        r.t_ns = i * 1'000'000;
        while (!rec.push(r)) {
          ++full_h;
          std::this_thread::yield();
        }
      }
    });
    std::thread analysis([&] {
      for (std::int64_t i = 0; i < kAnalysis; ++i) {
        AnalysisRecord r;
        r.t_ns = i * 10'000'000;
        r.sequence = static_cast<std::uint64_t>(i);
        while (!rec.push(r)) {
          ++full_a;
          std::this_thread::yield();
        }
      }
    });
    haptic.join();
    analysis.join();
    rec.stop_writer();
    EXPECT_EQ(rec.haptic_rows(), static_cast<std::uint64_t>(kHaptic));
    EXPECT_EQ(rec.analysis_rows(), static_cast<std::uint64_t>(kAnalysis));
    EXPECT_EQ(rec.drops(), full_h + full_a) << "each refused push counted once";
  }
  // The files hold every row in order (first field: t_s).
  for (const auto& [file, n, step_ns] : {std::tuple{"haptic.csv", kHaptic, std::int64_t{1'000'000}},
                                         std::tuple{"analysis.csv", kAnalysis, std::int64_t{10'000'000}}}) {
    std::ifstream in(dir / file);
    std::string line;
    ASSERT_TRUE(std::getline(in, line)) << file;  // header
    std::int64_t rows = 0;
    while (std::getline(in, line)) {
      const double t_s = std::stod(line.substr(0, line.find(',')));
      ASSERT_NEAR(t_s, static_cast<double>(rows * step_ns) * 1e-9, 1e-9) << file << " row " << rows;
      ++rows;
    }
    EXPECT_EQ(rows, n) << file;
  }
}

// The whole station in real time on the loopback mill: the haptic and
// analysis threads, the recorder's writer, status arriving on the analysis
// thread, and the display read from the main thread. No figure of timing is
// checked (the host is shared); what is checked is that every iteration was
// recorded and nothing was dropped.
TEST(StationThreads, RealTimeRunRecordsEveryIteration) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.lockstep = false;
  spec.realtime_priority = false;
  spec.duration_s = 1.0;
  spec.record_dir = kTmp + "/rec_realtime";
  auto run = make_run(spec);
  run->run();
  const OperatorStationApp& app = *run->app;
  auto iterations = [](const LoopTiming* t) -> std::uint64_t { return t == nullptr ? 0 : t->iterations; };
  const std::uint64_t haptic_iterations = iterations(app.haptic_timing());
  const std::uint64_t analysis_iterations = iterations(app.analysis_timing());
  EXPECT_GT(haptic_iterations, 0u);
  EXPECT_GT(analysis_iterations, 0u);
  const Recorder* rec = run->app->recorder();
  ASSERT_NE(rec, nullptr);
  EXPECT_EQ(rec->drops(), 0u);
  EXPECT_EQ(rec->haptic_rows(), haptic_iterations);
  EXPECT_EQ(rec->analysis_rows(), analysis_iterations);
  EXPECT_GT(app.statuses_received(), 0u);
  EXPECT_FALSE(run->app->display_line().empty());
}

}  // namespace
}  // namespace telemill
