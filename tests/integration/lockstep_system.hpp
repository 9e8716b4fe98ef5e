#pragma once
// Both halves in one process on one simulated clock, joined by SimLink: the
// operator station (simulated operator on a scripted task) and the machine
// site (validator, playout, interpolator, simulated stepper mill). Runs are
// deterministic, so runs at different link delays can be compared bit for bit.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "run_setup.hpp"
#include "sim_link.hpp"
#include "telemill/machine_site/app.hpp"

namespace telemill::testing {

struct MachineSample {
  std::int64_t t_ns;
  MachinePoint table_p_M;
  MachinePoint commanded_p_M;
};

struct LockstepResult {
  std::vector<Setpoint> sent;          // every setpoint the station sent, in order
  std::vector<MachineSample> machine;  // the machine at every servo cycle
  MachineStatus final_status{};
  double station_duration_s{0.0};
  AnalysisStats station{};           // the station's analysis loop at the end
  std::uint64_t setpoints_dropped{0};  // by the outage below
};

struct LockstepOptions {
  std::string machine{"sherline-2001"};
  std::string task{"trace-bump"};
  Nanos delay{0};
  double duration_s{0.0};  // 0: the task's length
  double playout_latency_s{0.3};
  std::filesystem::path record_dir;
  std::uint64_t seed{1};
  // An outage of the station-to-machine direction (0 length: none).
  Nanos outage_at{0};
  Nanos outage_for{0};
};

LockstepResult run_lockstep(const LockstepOptions& o);

}  // namespace telemill::testing
