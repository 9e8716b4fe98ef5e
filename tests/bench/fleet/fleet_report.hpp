#pragma once
// What one run measured, its summary statistics, the table and the JSON.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fleet_options.hpp"

namespace telemill::fleet {

struct ProcResult {
  bool connected{false};
  bool exited_early{false};
  double discovery_ms{0.0};  // spawn to CONNECTED, when connected
  double cpu_pct{0.0};       // of one core, over the steady window
  double cpu_start_s{0.0};   // CPU time from its start to the window: discovery's cost
  double rss_mib{0.0};
  double pss_mib{-1.0};
  int threads{0};
};

struct StationRate {
  int machines{0};
  double expected_hz{0.0};     // machines x 50 Hz
  double received_hz{0.0};     // all its machines together, over the window
  double min_machine_hz{0.0};  // its slowest machine
  int silent_machines{0};      // no status in the window
  unsigned long long refused{0};
};

struct RunResult {
  Discovery mode{Discovery::simple};
  int sites{0};
  int stations{0};
  double window_s{0.0};
  double load_at_start[3]{0, 0, 0};  // before the first child: the host without the fleet
  double load_before[3]{0, 0, 0};
  double load_after[3]{0, 0, 0};
  int cores{0};
  std::vector<ProcResult> site;
  std::vector<ProcResult> station;
  std::vector<ProcResult> server;  // empty in simple mode
  std::vector<StationRate> rates;
  std::vector<double> site_sent_hz;
  bool interrupted{false};
  std::vector<std::string> problems;  // functional facts that failed
};

struct Summary {
  std::size_t n{0};
  double p50{0}, p90{0}, p95{0}, max{0};
};
Summary summarize(std::vector<double> v);

void print_table(const RunResult& r);
nlohmann::json to_json(const RunResult& r);

}  // namespace telemill::fleet
