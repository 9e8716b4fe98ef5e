#include "summary.hpp"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace telemill::demo {

namespace {

using nlohmann::json;

json load(const std::filesystem::path& p, const char* who) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error(std::string(who) + " wrote no summary (" + p.string() + "); see its log");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(p.string() + ": not valid JSON: " + e.what());
  }
}

// j at a dotted path, or `fallback` when any part is missing.
json at(const json& j, const std::string& dotted, json fallback = nullptr) {
  const json* cur = &j;
  std::size_t start = 0;
  while (start <= dotted.size()) {
    const std::size_t dot = dotted.find('.', start);
    const std::string key = dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!cur->is_object() || !cur->contains(key)) return fallback;
    cur = &(*cur)[key];
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return *cur;
}

std::uint64_t u64(const json& j, const std::string& path) {
  return at(j, path, 0).get<std::uint64_t>();
}
double num(const json& j, const std::string& path) {
  return at(j, path, 0.0).get<double>();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

Summary merge(const SummaryInputs& in) {
  const json st = load(in.station_file, "the operator station");
  const json ma = load(in.machine_file, "the machine site");

  json s;
  s["delay_ms"] = std::chrono::duration<double, std::milli>(in.delay).count();
  s["duration_s"] = std::chrono::duration<double>(in.duration).count();

  const json ht = at(st, "haptic.timing", json::object());
  s["haptic_loop"] = {{"rate_hz", num(st, "haptic_rate_hz")},
                      {"period_jitter_us",
                       {{"p50", num(ht, "period_error.p50_us")},
                        {"p99", num(ht, "period_error.p99_us")},
                        {"p999", num(ht, "period_error.p999_us")},
                        {"max", num(ht, "period_error.max_us")}}},
                      {"overruns", u64(ht, "overruns")},
                      {"body_us", {{"p50", num(ht, "body.p50_us")}, {"p99", num(ht, "body.p99_us")}}}};
  const json at_ = at(st, "analysis.timing", json::object());
  s["analysis_loop"] = {{"rate_hz", num(st, "analysis_rate_hz")},
                        {"step_us", {{"p50", num(at_, "body.p50_us")}, {"p99", num(at_, "body.p99_us")}}},
                        {"flag_steps", at(st, "analysis.flag_steps", json::object())}};

  const std::uint64_t sent = u64(st, "analysis.setpoints_sent");
  const std::uint64_t received = u64(ma, "counters.received");
  const std::uint64_t executed = u64(ma, "counters.executed");
  // A fault test kills one side on purpose: what was in flight then is not
  // "lost by the link". Only a clean run counts sent - received as lost.
  const bool clean = in.fault.empty();
  s["link"] = {{"setpoints_sent", sent},
               {"setpoints_received", received},
               {"setpoints_executed", executed},
               {"setpoints_lost", clean ? (sent > received ? sent - received : 0) : 0},
               {"setpoints_recovered", u64(ma, "link.recovered")},
               {"latency_ms",
                {{"p50", num(ma, "link.latency_ms.p50")},
                 {"p99", num(ma, "link.latency_ms.p99")},
                 {"max", num(ma, "link.latency_ms.max")}}},
               // The heartbeat ping, on each side's own clock (valid across hosts).
               {"round_trip_ms",
                {{"count", u64(st, "dds.round_trip_ms.count")},
                 {"p50", num(st, "dds.round_trip_ms.p50")},
                 {"p99", num(st, "dds.round_trip_ms.p99")},
                 {"max", num(st, "dds.round_trip_ms.max")}}},
               {"round_trip_ms_at_machine",
                {{"count", u64(ma, "link.round_trip_ms.count")},
                 {"p50", num(ma, "link.round_trip_ms.p50")},
                 {"p99", num(ma, "link.round_trip_ms.p99")},
                 {"max", num(ma, "link.round_trip_ms.max")}}},
               {"lost_events_at_station", u64(st, "link.lost_events")},
               {"regained_events_at_station", u64(st, "link.regained_events")},
               {"lost_events_at_machine", u64(ma, "link.lost_events")}};
  // How long after the kill the other side said so (same host, same clock).
  if (in.kill_mono_s > 0) {
    const json& other = in.fault == "machine" ? st : ma;
    const double lost_at = num(other, in.fault == "machine" ? "dds.first_lost_mono_s" : "link.first_lost_mono_s");
    s["link"][in.fault == "machine" ? "station_detect_s" : "machine_detect_s"] =
        lost_at > 0 ? lost_at - in.kill_mono_s : -1.0;
  }

  s["machine"] = {{"steps_lost", u64(ma, "counters.steps_lost")},
                  {"steps_commanded", u64(ma, "counters.steps_commanded")},
                  {"tracking_error_mm", {{"max", num(ma, "max_tracking_error_mm")}}},
                  {"stencil_violations", u64(ma, "monitor.stencil_violations")},
                  {"envelope_violations", u64(ma, "monitor.envelope_violations")},
                  {"limit_violations", u64(ma, "monitor.limit_violations")},
                  {"rejected", u64(ma, "counters.rejected_total")},
                  {"rejected_by_reason", at(ma, "counters.rejected", json::object())},
                  {"holds", u64(ma, "counters.holds")},
                  {"state", at(ma, "state", "unknown")},
                  {"reason", at(ma, "reason", "")},
                  {"playout_latency_ms", 1e3 * num(ma, "playout_latency_s")},
                  {"tracking_error_incl_takeup_mm", num(ma, "max_tracking_error_incl_takeup_mm")},
                  {"servo",
                   {{"cycles", u64(ma, "loop.cycles")},
                    {"overruns", u64(ma, "loop.overruns")},
                    {"stall_catchups", u64(ma, "loop.stall_catchups")},
                    {"max_late_us", num(ma, "loop.max_late_us")}}}};
  if (!in.first_machine_file.empty() && in.first_machine_file != in.machine_file &&
      std::filesystem::exists(in.first_machine_file)) {
    s["machine"]["first_incarnation"] = load(in.first_machine_file, "the first machine site");
  }

  const double steps = num(st, "haptic.steps");
  s["force"] = {{"max_n", num(st, "haptic.max_force_n")},
                {"limit_n", num(st, "gains.force_limit_n")},
                {"saturated_fraction", steps > 0 ? num(st, "haptic.saturated_steps") / steps : 0.0}};
  s["recorder"] = at(st, "recorder", json::object());
  s["fault"] = in.fault;
  s["exit"] = {{"operator_station", in.station_exit}, {"machine_site", in.machine_exit}};

  std::string problems;
  auto problem = [&](const std::string& p) { problems += (problems.empty() ? "" : "; ") + p; };
  if (clean && in.station_exit != 0) problem("operator station exited with " + std::to_string(in.station_exit));
  if (in.machine_exit != 0 && in.machine_exit != 143)
    problem("machine site exited with " + std::to_string(in.machine_exit));
  if (clean && s["link"]["setpoints_lost"].get<std::uint64_t>() > 0) problem("setpoints lost on the link");
  if (clean && executed != sent)
    problem("machine executed " + std::to_string(executed) + " of " + std::to_string(sent));
  if (s["machine"]["steps_lost"].get<std::uint64_t>() > 0) problem("steps lost");
  for (const char* v : {"stencil_violations", "envelope_violations", "limit_violations"}) {
    if (s["machine"][v].get<std::uint64_t>() > 0) problem(std::string(v));
  }
  if (!at(st, "ok", false).get<bool>()) problem("operator station: " + at(st, "problems", "").get<std::string>());
  s["ok"] = problems.empty();
  s["problems"] = problems;

  std::ostringstream h;
  h << "telemill demo summary\n"
    << "  link        one-way delay " << fmt("%.0f", s["delay_ms"].get<double>()) << " ms; sent " << sent
    << ", received " << received << ", executed " << executed << ", lost " << s["link"]["setpoints_lost"]
    << "; latency p50 " << fmt("%.1f", num(s, "link.latency_ms.p50")) << " ms, p99 "
    << fmt("%.1f", num(s, "link.latency_ms.p99")) << " ms; round trip p50 "
    << fmt("%.1f", num(s, "link.round_trip_ms.p50")) << " ms, p99 " << fmt("%.1f", num(s, "link.round_trip_ms.p99"))
    << " ms\n"
    << "  haptic      " << fmt("%.0f", num(s, "haptic_loop.rate_hz")) << " Hz, period jitter p50 "
    << fmt("%.1f", num(s, "haptic_loop.period_jitter_us.p50")) << " us, p99 "
    << fmt("%.1f", num(s, "haptic_loop.period_jitter_us.p99")) << " us, max "
    << fmt("%.0f", num(s, "haptic_loop.period_jitter_us.max")) << " us, overruns " << u64(s, "haptic_loop.overruns")
    << "\n"
    << "  analysis    " << fmt("%.0f", num(s, "analysis_loop.rate_hz")) << " Hz, step p50 "
    << fmt("%.2f", num(s, "analysis_loop.step_us.p50")) << " us, p99 "
    << fmt("%.2f", num(s, "analysis_loop.step_us.p99")) << " us\n"
    << "  machine     " << s["machine"]["state"].get<std::string>() << ", steps lost " << s["machine"]["steps_lost"]
    << ", max tracking error " << fmt("%.4f", num(s, "machine.tracking_error_mm.max")) << " mm, violations: stencil "
    << s["machine"]["stencil_violations"] << ", envelope " << s["machine"]["envelope_violations"] << ", limits "
    << s["machine"]["limit_violations"] << "\n"
    << "  force       max " << fmt("%.2f", num(s, "force.max_n")) << " N of " << fmt("%.1f", num(s, "force.limit_n"))
    << " N, saturated " << fmt("%.1f", 100.0 * num(s, "force.saturated_fraction")) << " % of the time\n"
    << "  result      " << (problems.empty() ? "OK" : "FAILED: " + problems) << "\n";

  Summary out;
  out.json = s.dump(2);
  out.human = h.str();
  out.ok = problems.empty();
  return out;
}

}  // namespace telemill::demo
