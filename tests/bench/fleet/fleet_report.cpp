#include "fleet_report.hpp"

#include <algorithm>
#include <cstdio>

namespace telemill::fleet {

Summary summarize(std::vector<double> v) {
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
  };
  s.p50 = pct(0.50);
  s.p90 = pct(0.90);
  s.p95 = pct(0.95);
  s.max = v.back();
  return s;
}

namespace {

template <class F>
std::vector<double> field(const std::vector<ProcResult>& v, F f, bool connected_only = false) {
  std::vector<double> out;
  for (const auto& p : v) {
    if (connected_only && !p.connected) continue;
    const double x = f(p);
    if (x >= 0.0) out.push_back(x);
  }
  return out;
}

int connected(const std::vector<ProcResult>& v) {
  return static_cast<int>(std::count_if(v.begin(), v.end(), [](const ProcResult& p) { return p.connected; }));
}

void print_row(const char* name, const std::vector<ProcResult>& v) {
  if (v.empty()) return;
  const Summary d = summarize(field(
      v, [](const ProcResult& p) { return p.discovery_ms; }, true));
  const Summary c = summarize(field(v, [](const ProcResult& p) { return p.cpu_pct; }));
  const Summary r = summarize(field(v, [](const ProcResult& p) { return p.rss_mib; }));
  const Summary s = summarize(field(v, [](const ProcResult& p) { return p.pss_mib; }));
  const Summary t = summarize(field(v, [](const ProcResult& p) { return static_cast<double>(p.threads); }));
  std::printf("%-9s %4zu %5d | %8.1f %8.1f %8.1f | %6.2f %6.2f | %6.1f %6.1f | %6.1f %6.1f | %4.0f\n", name, v.size(),
              connected(v), d.p50, d.p95, d.max, c.p50, c.p90, r.p50, r.max, s.p50, s.max, t.p50);
}

nlohmann::json role_json(const std::vector<ProcResult>& v) {
  auto j4 = [](const Summary& s) {
    return nlohmann::json{{"p50", s.p50}, {"p90", s.p90}, {"p95", s.p95}, {"max", s.max}};
  };
  return {
      {"count", v.size()},
      {"connected", connected(v)},
      {"exited_early", std::count_if(v.begin(), v.end(), [](const ProcResult& p) { return p.exited_early; })},
      {"discovery_ms", j4(summarize(field(
                           v, [](const ProcResult& p) { return p.discovery_ms; }, true)))},
      {"cpu_pct_of_one_core", j4(summarize(field(v, [](const ProcResult& p) { return p.cpu_pct; })))},
      {"cpu_s_before_window", j4(summarize(field(v, [](const ProcResult& p) { return p.cpu_start_s; })))},
      {"rss_mib", j4(summarize(field(v, [](const ProcResult& p) { return p.rss_mib; })))},
      {"pss_mib", j4(summarize(field(v, [](const ProcResult& p) { return p.pss_mib; })))},
      {"threads", j4(summarize(field(v, [](const ProcResult& p) { return static_cast<double>(p.threads); })))},
  };
}

double total_cpu(const RunResult& r) {
  double t = 0.0;
  for (const auto* v : {&r.site, &r.station, &r.server}) {
    for (const auto& p : *v) t += p.cpu_pct;
  }
  return t;
}

double total_cpu_before_window(const RunResult& r) {
  double t = 0.0;
  for (const auto* v : {&r.site, &r.station, &r.server}) {
    for (const auto& p : *v) t += p.cpu_start_s;
  }
  return t;
}

}  // namespace

void print_table(const RunResult& r) {
  const int per = r.sites / r.stations;
  std::printf(
      "\nfleet on one domain: %d machine sites, %d stations (%d%s machines each), status 50 Hz, discovery %s, "
      "window %.1f s\n",
      r.sites, r.stations, per, r.sites % r.stations != 0 ? "+" : "", to_string(r.mode), r.window_s);
  std::printf(
      "host: %d cores; load average %.2f %.2f %.2f before the fleet started (the fleet's own threads count in the "
      "next two), %.2f before the window, %.2f after\n",
      r.cores, r.load_at_start[0], r.load_at_start[1], r.load_at_start[2], r.load_before[0], r.load_after[0]);
  std::printf("%-9s %4s %5s | %8s %8s %8s | %6s %6s | %6s %6s | %6s %6s | %4s\n", "role", "n", "conn", "disc p50",
              "p95 ms", "max ms", "cpu%50", "cpu%90", "RSS50", "RSSmax", "PSS50", "PSSmax", "thr");
  print_row("sites", r.site);
  print_row("stations", r.station);
  print_row("server", r.server);
  std::vector<double> share, min_machine;
  int silent = 0;
  unsigned long long refused = 0;
  for (const auto& s : r.rates) {
    share.push_back(s.expected_hz > 0 ? s.received_hz / s.expected_hz : 0.0);
    min_machine.push_back(s.min_machine_hz);
    silent += s.silent_machines;
    refused += s.refused;
  }
  const Summary sh = summarize(share);
  const Summary sent = summarize(r.site_sent_hz);
  std::printf(
      "status: sent per site p50 %.1f Hz; received at the stations %.1f%% of 50 Hz per machine (p50 of stations), "
      "worst station %.1f%%;\n        slowest machine %.1f Hz; machines silent in the window %d; refused %llu\n",
      sent.p50, 100.0 * sh.p50, 100.0 * (share.empty() ? 0.0 : *std::min_element(share.begin(), share.end())),
      min_machine.empty() ? 0.0 : *std::min_element(min_machine.begin(), min_machine.end()), silent, refused);
  std::printf(
      "all participants together: %.1f%% of one core in the window (the host has %d); %.1f CPU-s from their start "
      "to the window (discovery and 2 s of settling)\n",
      total_cpu(r), r.cores, total_cpu_before_window(r));
  for (const auto& p : r.problems) std::printf("PROBLEM: %s\n", p.c_str());
  std::fflush(stdout);
}

nlohmann::json to_json(const RunResult& r) {
  nlohmann::json rates = nlohmann::json::array();
  int silent = 0;
  for (const auto& s : r.rates) {
    silent += s.silent_machines;
    rates.push_back({{"machines", s.machines},
                     {"expected_hz", s.expected_hz},
                     {"received_hz", s.received_hz},
                     {"min_machine_hz", s.min_machine_hz},
                     {"silent_machines", s.silent_machines},
                     {"refused", s.refused}});
  }
  nlohmann::json j{
      {"mode", to_string(r.mode)},
      {"sites", r.sites},
      {"stations", r.stations},
      {"status_hz", 50},
      {"window_s", r.window_s},
      {"cores", r.cores},
      {"load_at_start", {r.load_at_start[0], r.load_at_start[1], r.load_at_start[2]}},
      {"load_before", {r.load_before[0], r.load_before[1], r.load_before[2]}},
      {"load_after", {r.load_after[0], r.load_after[1], r.load_after[2]}},
      {"site", role_json(r.site)},
      {"station", role_json(r.station)},
      {"station_rates", rates},
      {"machines_silent_in_window", silent},
      {"site_sent_hz", {{"p50", summarize(r.site_sent_hz).p50}}},
      {"total_cpu_pct_of_one_core", total_cpu(r)},
      {"total_cpu_s_before_window", total_cpu_before_window(r)},
      {"interrupted", r.interrupted},
      {"problems", r.problems},
      {"ok", r.problems.empty() && !r.interrupted},
  };
  if (!r.server.empty()) j["server"] = role_json(r.server);
  return j;
}

}  // namespace telemill::fleet
