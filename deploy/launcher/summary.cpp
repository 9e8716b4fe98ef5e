#include "summary.hpp"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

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

// A count as a process wrote it: missing, negative or not a number is 0, so
// no field can wrap into a huge figure here.
std::uint64_t u64(const json& j, const std::string& path) {
  const json v = at(j, path, 0);
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer()) return v.get<std::int64_t>() < 0 ? 0 : static_cast<std::uint64_t>(v.get<std::int64_t>());
  if (v.is_number_float()) {
    const double d = v.get<double>();
    return d > 0.0 && d < 1.8e19 ? static_cast<std::uint64_t>(d) : 0;
  }
  return 0;
}
std::uint64_t minus(std::uint64_t a, std::uint64_t b) {
  return a > b ? a - b : 0;
}
std::string text(const json& j, const std::string& path) {
  const json v = at(j, path, "");
  return v.is_string() ? v.get<std::string>() : std::string();
}
double num(const json& j, const std::string& path) {
  return at(j, path, 0.0).get<double>();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// A time span on CLOCK_MONOTONIC seconds, closed at both ends.
struct Window {
  double from_s;
  double to_s;
  bool contains(double t) const { return t >= from_s && t <= to_s; }
};

// The setpoints one station's recording shows sent (rows with a sequence
// number), split by their send time.
struct SentSplit {
  bool read{false};
  std::uint64_t sent{0};
  std::uint64_t in_outages{0};
  std::uint64_t before{0};  // sent before `before_s`, outside every window
};

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> f;
  std::size_t start = 0;
  while (true) {
    const std::size_t c = line.find(',', start);
    f.push_back(line.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return f;
}

// A killed station's last line may be cut off: a row that does not parse is
// not counted, so its count is a lower bound.
SentSplit split_recording(const std::filesystem::path& file, const std::vector<Window>& windows, double before_s) {
  SentSplit out;
  std::ifstream in(file);
  std::string line;
  if (!in || !std::getline(in, line)) return out;
  const std::vector<std::string> header = split_csv(line);
  std::size_t t_col = header.size(), seq_col = header.size();
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "t_s") t_col = i;
    if (header[i] == "sequence") seq_col = i;
  }
  if (t_col == header.size() || seq_col == header.size()) return out;
  out.read = true;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split_csv(line);
    if (f.size() != header.size()) continue;
    double t = 0.0;
    std::uint64_t seq = 0;
    try {
      t = std::stod(f[t_col]);
      seq = std::stoull(f[seq_col]);
    } catch (const std::exception&) {
      continue;
    }
    if (seq == 0) continue;  // an analysis step that sent nothing
    ++out.sent;
    bool inside = false;
    for (const Window& w : windows) inside = inside || w.contains(t);
    if (inside) {
      ++out.in_outages;
    } else if (t < before_s) {
      ++out.before;
    }
  }
  return out;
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
  const bool clean = in.fault.empty();

  // Declared outages: a stall, and a killed process until it started again.
  // What was sent into one (or was in flight when it began: the window opens
  // one expected delay earlier) is counted apart, never as lost.
  const double margin_s = std::chrono::duration<double>(in.delay + in.jitter).count();
  std::vector<Window> windows;
  const json opened = at(ma, "link.opened_mono_s", json::array());
  const bool machine_opened = opened.is_array() && opened.size() == 2 && opened[0].is_number() &&
                              opened[1].is_number() && opened[0].get<double>() > 0.0 && !in.restarted;
  if (in.stall_from_mono_s >= 0.0 && machine_opened) {
    // Only the machine's stall drops setpoints: those that would arrive in
    // it, its start known to within the time its link took to open.
    const double at_s = std::chrono::duration<double>(in.stall_at).count();
    const double for_s = std::chrono::duration<double>(in.stall_for).count();
    const double jitter_s = std::chrono::duration<double>(in.jitter).count();
    const double delay_s = std::chrono::duration<double>(in.delay).count();
    windows.push_back({opened[0].get<double>() + at_s - delay_s - jitter_s,
                       opened[1].get<double>() + at_s + for_s - delay_s + jitter_s});
  } else if (in.stall_from_mono_s >= 0.0) {
    windows.push_back({in.stall_from_mono_s - margin_s, in.stall_to_mono_s});
  }
  if (in.kill_mono_s >= 0.0) {
    windows.push_back({in.kill_mono_s - margin_s, in.restart_mono_s >= 0.0 ? in.restart_mono_s : 1e300});
  }
  // The killed machine wrote nothing: what it executed before the kill
  // cannot be told, so what was sent to it is counted apart too.
  const double killed_machine_before_s = in.fault == "machine" ? in.kill_mono_s - margin_s : -1e300;
  const SentSplit rec =
      windows.empty() ? SentSplit{} : split_recording(in.station_recording, windows, killed_machine_before_s);
  SentSplit killed;
  if (in.fault == "operator" && !in.killed_station_recording.empty()) {
    killed = split_recording(in.killed_station_recording, windows, -1e300);
  }
  const std::uint64_t sent_in_outages = rec.in_outages + killed.in_outages;
  const std::uint64_t sent_to_killed_machine = rec.before;
  const std::uint64_t expected = minus(sent + killed.sent, sent_in_outages + sent_to_killed_machine);
  const double share = expected > 0 ? static_cast<double>(executed) / static_cast<double>(expected) : 1.0;

  s["link"] = {{"setpoints_sent", sent},
               {"setpoints_received", received},
               {"setpoints_executed", executed},
               {"setpoints_lost", minus(expected, received)},
               {"sent_in_outages", sent_in_outages},
               {"sent_to_killed_machine", sent_to_killed_machine},
               {"sent_by_killed_station", killed.sent},
               {"setpoints_expected", expected},
               {"executed_share", share},
               {"setpoints_recovered", u64(ma, "link.recovered")},
               {"setpoints_missing", u64(ma, "link.missing")},
               {"setpoints_duplicate", u64(ma, "link.duplicates")},
               {"samples_far_ahead", u64(ma, "link.samples_far_ahead")},
               {"samples_invalid", u64(ma, "link.samples_invalid")},
               // Another machine's setpoints or commands handed to the station's link: wiring errors.
               {"setpoints_refused_at_station", u64(st, "dds.setpoints_refused_local")},
               {"commands_refused_at_station", u64(st, "dds.commands_refused_local")},
               {"latency_ms",
                {{"count", u64(ma, "link.latency_ms.count")},
                 {"p50", num(ma, "link.latency_ms.p50")},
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

  // Every machine hold must be recovered (the station opened a new session
  // the machine accepted) or explained: the stream running dry at the end, a
  // declared stall or kill the station did not recover from, or the reason
  // the station gives for waiting on the operator.
  const std::uint64_t holds = u64(ma, "counters.holds");
  const std::uint64_t recoveries = u64(st, "analysis.recoveries");
  const std::string awaiting = text(st, "analysis.awaiting_operator");
  const bool drained = text(ma, "state") == "HOLD" && text(ma, "reason") == "setpoint missing at playout time";
  const std::uint64_t declared = windows.size();
  const std::uint64_t unrecovered = minus(holds, (drained ? 1 : 0) + recoveries);
  const std::uint64_t explained = minus(declared, recoveries) + (awaiting.empty() ? 0 : 1);
  s["holds"] = {{"machine", holds},
                {"seen_by_station", u64(st, "analysis.holds_seen")},
                {"recovered", recoveries},
                {"drained_at_end", drained},
                {"declared_outages", declared},
                {"unexplained", minus(unrecovered, explained)},
                {"awaiting_operator", awaiting}};

  std::string problems;
  auto problem = [&](const std::string& p) { problems += (problems.empty() ? "" : "; ") + p; };
  if (clean && in.station_exit != 0) problem("operator station exited with " + std::to_string(in.station_exit));
  if (in.machine_exit != 0 && in.machine_exit != 143)
    problem("machine site exited with " + std::to_string(in.machine_exit));
  if (!windows.empty() && !rec.read) {
    problem("cannot tell which setpoints were sent in the declared outages: no readable recording " +
            in.station_recording.string());
  }
  if (static_cast<double>(executed) < kExpectedExecutedShare * static_cast<double>(expected)) {
    problem("machine executed " + std::to_string(executed) + " of " + std::to_string(expected) + " setpoints" +
            (windows.empty() ? std::string() : " sent outside declared outages") + " (" + fmt("%.1f", 100.0 * share) +
            " %, needs " + fmt("%.0f", 100.0 * kExpectedExecutedShare) + " %)");
  }
  if (in.fault == "machine" && in.restarted && executed == 0) {
    problem("machine restarted and was not re-homed (operator action: enable, home)");
  }
  if (unrecovered > explained) {
    problem(std::to_string(unrecovered - explained) +
            " machine hold(s) neither recovered nor explained (last: " + text(ma, "reason") + ")");
  }
  if (s["machine"]["steps_lost"].get<std::uint64_t>() > 0) problem("steps lost");
  for (const char* what : {"setpoints", "commands"}) {
    const std::uint64_t n = u64(s, "link." + std::string(what) + "_refused_at_station");
    if (n > 0) {
      problem("the station's link refused " + std::to_string(n) + " " + what + " for another machine (a wiring error)");
    }
  }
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
    << (u64(s, "link.latency_ms.count") == 0
            ? std::string("; no latency measured (no setpoint seen for the first time)")
            : "; latency p50 " + fmt("%.1f", num(s, "link.latency_ms.p50")) + " ms, p99 " +
                  fmt("%.1f", num(s, "link.latency_ms.p99")) + " ms")
    << "; round trip p50 " << fmt("%.1f", num(s, "link.round_trip_ms.p50")) << " ms, p99 "
    << fmt("%.1f", num(s, "link.round_trip_ms.p99")) << " ms\n"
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
    << "  holds       " << holds << ", recovered " << recoveries << (drained ? ", the stream ran dry at the end" : "")
    << (awaiting.empty() ? std::string() : ", awaiting the operator: " + awaiting) << "\n";
  if (!windows.empty()) {
    h << "  outages     " << windows.size() << " declared; sent in them " << sent_in_outages
      << ", to the killed machine " << sent_to_killed_machine << "; executed " << executed << " of the " << expected
      << " sent outside (" << fmt("%.1f", 100.0 * share) << " %)\n";
  }
  h << "  result      " << (problems.empty() ? "OK" : "FAILED: " + problems) << "\n";

  Summary out;
  out.json = s.dump(2);
  out.human = h.str();
  out.ok = problems.empty();
  return out;
}

}  // namespace telemill::demo
