// MachineSiteApp: lock-step stepping, the CSV replay and the summary.

#include <nlohmann/json.hpp>

#include "support.hpp"
#include "telemill/machine_site/setpoint_csv.hpp"
#include "telemill/machine_site/summary.hpp"

namespace telemill::machine_site::test {
namespace {

TEST(SetpointCsv, RoundTripsAndNamesBadLines) {
  std::vector<TimedSetpoint> s(2);
  s[0].rx_s = 0.5;
  s[0].sp.session_id = 3;
  s[0].sp.sequence = 1;
  s[0].sp.period_ns = 33'333'333;
  s[0].sp.p_M = MachinePoint(1.25, 2.5, 3.75);
  s[1] = s[0];
  s[1].rx_s = 0.6;
  s[1].sp.sequence = 2;
  const auto back = parse_setpoint_csv(format_setpoint_csv(s), "mem", 9);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].sp.sequence, 2u);
  EXPECT_EQ(back[1].sp.machine_id, 9u);
  EXPECT_EQ(back[0].sp.p_M, s[0].sp.p_M);
  try {
    parse_setpoint_csv("rx_s,...\n0.1,1,1,0,33333333,1,2\n", "f.csv", 1);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).find("f.csv:2: expected 8 fields"), 0u);
  }
  try {
    parse_setpoint_csv("0.1,1,x,0,33333333,1,2,3\n", "f.csv", 1);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "f.csv:1: sequence: cannot parse 'x'");
  }
}

TEST(App, ReplaysACsvStreamInLockStep) {
  const MachineProfile p = sherline();
  SimClock clock(MonoTime{0});
  KeepingSink sink;
  MachineSiteApp app(p, CoreConfig{}, make_backend("sim", drive_for(p), clock.now()), sink, clock);
  std::mt19937_64 rng(5);
  const MachinePoint start(20.0, 10.0, 10.0);
  const auto sps = feasible_stream(spec_from(p, 2.0), start, rng, 0);
  std::vector<TimedSetpoint> ts;
  for (const Setpoint& s : sps) ts.push_back({0.1 + static_cast<double>(s.source_time_ns) * 1e-9, s});
  const auto parsed = parse_setpoint_csv(format_setpoint_csv(ts), "mem", 1);
  CsvReplay replay(parsed, app.inbox(), MonoTime{0});
  app.set_cycle_hook(&replay);
  Command c;
  c.machine_id = 1;
  c.type = CommandType::enable;
  app.inbox().on_command(c, clock.now());
  c.type = CommandType::home;
  c.p_M = start;
  app.inbox().on_command(c, clock.now());
  app.step_to(MonoTime{0} + seconds_to_nanos(3.0));
  EXPECT_TRUE(replay.done());
  EXPECT_EQ(app.loop_stats().cycles, 3001u);
  const MachineStatus& st = app.core().status();
  EXPECT_EQ(st.counters.executed, sps.size());
  EXPECT_EQ(st.counters.rejected_total, 0u);
  EXPECT_EQ(st.state, MachineState::hold);
  EXPECT_EQ(st.reason, Reason::stream_starved);
  EXPECT_GT(sink.statuses, 140u);  // 50 Hz for 3 s
  EXPECT_LT(sink.statuses, 160u);
  const auto j = nlohmann::json::parse(summary_json(st, app.loop_stats(), app.backend().cycle_stats(), p.name, "sim"));
  EXPECT_EQ(j["state"], "HOLD");
  EXPECT_EQ(j["counters"]["executed"], sps.size());
  EXPECT_EQ(j["counters"]["steps_lost"], 0);
}

TEST(App, UnknownBackendIsAClearError) {
  const MachineProfile p = sherline();
  EXPECT_THROW(make_backend("grbl", drive_for(p), MonoTime{0}), std::invalid_argument);
}

TEST(App, BadConfigIsAClearError) {
  const MachineProfile p = sherline();
  SimClock clock;
  KeepingSink sink;
  CoreConfig cfg;
  cfg.servo_rate_hz = 0.0;
  try {
    MachineSiteApp app(p, cfg, make_backend("sim", drive_for(p), clock.now()), sink, clock);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).find("machine site: servo_rate_hz: must be finite and > 0"), 0u);
  }
}

}  // namespace
}  // namespace telemill::machine_site::test
