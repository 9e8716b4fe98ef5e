// Building blocks: histogram, lock-step scheduler, hand trajectory,
// configuration validation. The ones shared between threads are in
// test_threads.cpp.

#include <gtest/gtest.h>

#include "run_setup.hpp"
#include "telemill/operator_station/histogram.hpp"
#include "telemill/operator_station/lockstep.hpp"

namespace telemill {
namespace {

TEST(DurationHistogram, QuantilesWithinOneBin) {
  DurationHistogram h(1000, 100);                 // 1 µs bins to 100 µs
  for (int i = 1; i <= 1000; ++i) h.add(i * 50);  // 50 ns .. 50 µs uniformly
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_EQ(h.max_ns(), 50000);
  // True p50 is 25 µs, p99 is 49.5 µs: reported as the upper edge of their bin.
  EXPECT_GE(h.quantile_ns(0.5), 25000);
  EXPECT_LE(h.quantile_ns(0.5), 26000);
  EXPECT_GE(h.quantile_ns(0.99), 49500);
  EXPECT_LE(h.quantile_ns(0.99), 50000);
  EXPECT_EQ(h.quantile_ns(1.0), 50000);
  h.add(10'000'000);  // overflow bin keeps the exact max
  EXPECT_EQ(h.quantile_ns(1.0), 10'000'000);
  h.reset();
  EXPECT_EQ(h.quantile_ns(0.5), 0);
}

TEST(Lockstep, RunsTasksAtTheirDeadlinesInTimeOrder) {
  SimClock clock;
  LockstepScheduler s(clock);
  std::vector<std::pair<char, std::int64_t>> log;
  s.add("fast", 1000.0, MonoTime{0}, [&](MonoTime d) {
    EXPECT_EQ(clock.now(), d);
    log.emplace_back('h', d.ns);
  });
  s.add("slow", 30.0, MonoTime{0}, [&](MonoTime d) { log.emplace_back('a', d.ns); });
  s.run_until(MonoTime{100'000'000});
  std::size_t h = 0, a = 0;
  for (std::size_t i = 1; i < log.size(); ++i) EXPECT_LE(log[i - 1].second, log[i].second);
  for (auto& e : log) (e.first == 'h' ? h : a)++;
  EXPECT_EQ(h, 101u);  // 0, 1, ..., 100 ms
  EXPECT_EQ(a, 4u);    // 0, 33.3, 66.7, 100 ms
  // Ties go to the task added first; 30 Hz deadlines do not drift.
  EXPECT_EQ(log[0].first, 'h');
  EXPECT_EQ(log[1].first, 'a');
  EXPECT_EQ(log.back().second, 100'000'000);
  EXPECT_EQ(clock.now().ns, 100'000'000);
  s.run_until(MonoTime{3'000'000'000});
  EXPECT_EQ(s.next_deadline().ns, 3'001'000'000);
  EXPECT_THROW(s.add("bad", 0.0, MonoTime{0}, [](MonoTime) {}), std::invalid_argument);
}

TEST(HandTrajectory, InterpolatesAndHolds) {
  HandTrajectory t({{0.0, HapticPoint(0, 0, 0)}, {2.0, HapticPoint(20, 0, -10)}});
  HapticPoint p;
  HapticVec v;
  t.sample(1.0, p, v);
  EXPECT_DOUBLE_EQ(p.x(), 10.0);
  EXPECT_DOUBLE_EQ(v.x(), 10.0);
  EXPECT_DOUBLE_EQ(v.z(), -5.0);
  t.sample(5.0, p, v);
  EXPECT_DOUBLE_EQ(p.x(), 20.0);
  EXPECT_DOUBLE_EQ(v.x(), 0.0);
  EXPECT_THROW(HandTrajectory({{0.0, HapticPoint()}, {0.0, HapticPoint()}}), std::invalid_argument);
}

std::string error_of(const RunSpec& spec) {
  try {
    make_run(spec);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// Impossible configurations fail at set-up with a message naming the key.
TEST(Config, ImpossibleConfigurationsNameTheProblem) {
  RunSpec s;
  s.haptic_rate_hz = 50000;
  EXPECT_NE(error_of(s).find("haptic_rate_hz"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.analysis_rate_hz = 2000;
  EXPECT_NE(error_of(s).find("analysis_rate_hz"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.haptic_rate_hz = 200;
  s.analysis_rate_hz = 500;
  EXPECT_NE(error_of(s).find("must not exceed haptic_rate_hz"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.stiffness_n_per_m = 1e6;
  EXPECT_NE(error_of(s).find("stiffness"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.scale = -3;
  EXPECT_NE(error_of(s).find("scale"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.task = "juggle";
  EXPECT_NE(error_of(s).find("unknown task 'juggle'"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.scene = "moon";
  EXPECT_NE(error_of(s).find("moon"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.task = "thin-wall";
  s.scene = "plane";
  EXPECT_NE(error_of(s).find("needs a scene with a wall"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.machine = "no-such-mill";
  EXPECT_NE(error_of(s).find("no-such-mill"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.backend = "telepathy";
  EXPECT_NE(error_of(s).find("backend"), std::string::npos) << error_of(s);
  s = RunSpec{};
  s.hand.stiffness_n_per_m = -1;
  EXPECT_NE(error_of(s).find("hand.stiffness_n_per_m"), std::string::npos) << error_of(s);
  EXPECT_THROW(contact_model_from_string("glue"), ConfigError);
}

// The example SDK backend compiles, links, and reports a missing SDK clearly.
TEST(SdkBackend, MissingSdkIsAClearError) {
  RunSpec s;
  s.backend = "sdk";
  const std::string e = error_of(s);
  EXPECT_NE(e.find("haptic SDK: cannot open 'default'"), std::string::npos) << e;
}

}  // namespace
}  // namespace telemill
