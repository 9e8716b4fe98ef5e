#include "telemill/machine_site/summary.hpp"

#include <nlohmann/json.hpp>
#include <sstream>

namespace telemill::machine_site {

std::string summary_json(const MachineStatus& st, const LoopStats& loop, const DriveCycleStats& drive,
                         const std::string& profile, const std::string& backend) {
  nlohmann::json j;
  j["profile"] = profile;
  j["backend"] = backend;
  j["machine_id"] = st.machine_id;
  j["machine_time_s"] = static_cast<double>(st.machine_time_ns) * 1e-9;
  j["state"] = std::string(to_string(st.state));
  j["reason"] = std::string(to_string(st.reason));
  j["table_mm"] = {st.table_p_M.x(), st.table_p_M.y(), st.table_p_M.z()};
  j["motor_mm"] = {st.motor_p_M.x(), st.motor_p_M.y(), st.motor_p_M.z()};
  j["session_id"] = st.session_id;
  j["last_sequence"] = st.last_sequence;
  j["playout_depth"] = st.playout_depth;
  j["playout_latency_s"] = st.playout_latency_s;
  j["max_tracking_error_mm"] = st.max_tracking_error_mm;
  j["spindle"] = {{"on", st.spindle_on}, {"rpm", st.spindle_rpm}};
  j["coolant_on"] = st.coolant_on;
  const MachineCounters& c = st.counters;
  nlohmann::json rej = nlohmann::json::object();
  for (std::size_t i = 0; i < kReasonCount; ++i) {
    if (c.rejected[i] != 0) rej[std::string(to_string(static_cast<Reason>(i)))] = c.rejected[i];
  }
  j["counters"] = {{"received", c.received},
                   {"executed", c.executed},
                   {"rejected_total", c.rejected_total},
                   {"rejected", rej},
                   {"holds", c.holds},
                   {"steps_commanded", c.steps_commanded},
                   {"steps_taken", c.steps_taken},
                   {"steps_lost", c.steps_lost},
                   {"inbox_overflow", c.inbox_overflow}};
  j["loop"] = {{"cycles", loop.cycles},
               {"overruns", loop.overruns},
               {"stall_catchups", loop.stall_catchups},
               {"max_late_us", static_cast<double>(loop.max_late_ns) * 1e-3},
               {"max_cycle_us", static_cast<double>(loop.max_cycle_ns) * 1e-3}};
  j["drive"] = {{"reads", drive.reads},
                {"writes", drive.writes},
                {"failures", drive.failures},
                {"max_read_us", static_cast<double>(drive.max_read_ns) * 1e-3},
                {"max_write_us", static_cast<double>(drive.max_write_ns) * 1e-3}};
  return j.dump(2);
}

std::string streams_json(const MachineCore& core) {
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t i = 0; i < core.streams_kept(); ++i) {
    const StreamRecord& r = core.streams()[i];
    nlohmann::json e = {{"playout_latency_s", r.latency_s},
                        {"worst_late_s", r.worst_late_s},
                        {"late_after_end_s", r.late_after_end_s},
                        {"ended_by", r.ended ? std::string(to_string(r.ended_by)) : std::string("still running")}};
    if (r.link_spread_s >= 0.0) e["link_spread_s"] = r.link_spread_s;
    list.push_back(std::move(e));
  }
  return nlohmann::json{{"total", core.streams_total()}, {"first", list}}.dump();
}

std::string sim_summary_json(const SimMillBackend& sim) {
  nlohmann::json axes = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    const StepperAxisSim& a = sim.axis(i);
    nlohmann::json ax = {{"steps_lost", a.steps_lost()}, {"max_field_rate_mm_s", a.max_field_rate_mm_s()}};
    const SlipRecord& r = a.first_slip();
    if (r.seen) {
      ax["first_slip"] = {{"t_s", r.t_s},
                          {"lag_full_steps", r.lag_full_steps},
                          {"field_rate_mm_s", r.field_rate_mm_s},
                          {"rotor_speed_mm_s", r.rotor_speed_mm_s},
                          {"motor_mm", r.motor_mm},
                          {"table_mm", r.table_mm},
                          {"schedule_target_mm", r.schedule_target_mm},
                          {"schedule_end_s", r.schedule_end_s}};
    }
    axes.push_back(ax);
  }
  return nlohmann::json{{"axes", axes}}.dump();
}

std::string sim_slip_report(const SimMillBackend& sim) {
  std::ostringstream out;
  for (int i = 0; i < 3; ++i) {
    const StepperAxisSim& a = sim.axis(i);
    const SlipRecord& r = a.first_slip();
    if (!r.seen) continue;
    out << "axis "
        << "XYZ"[i] << " first slipped at t=" << r.t_s << " s: field lead " << r.lag_full_steps
        << " full steps, generator " << r.field_rate_mm_s << " mm/s, rotor " << r.rotor_speed_mm_s << " mm/s, motor "
        << r.motor_mm << " mm, table " << r.table_mm << " mm, schedule to " << r.schedule_target_mm
        << " mm by t=" << r.schedule_end_s << " s; fastest generator rate " << a.max_field_rate_mm_s() << " mm/s; "
        << a.steps_lost() << " steps lost\n";
  }
  return out.str();
}

}  // namespace telemill::machine_site
