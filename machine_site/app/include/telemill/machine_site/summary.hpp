#pragma once
// The end-of-run summary: final status and counters as JSON.

#include <string>

#include "telemill/core/messages.hpp"
#include "telemill/machine_site/app.hpp"
#include "telemill/machine_site/sim_mill.hpp"

namespace telemill::machine_site {

std::string summary_json(const MachineStatus& st, const LoopStats& loop, const DriveCycleStats& drive,
                         const std::string& profile, const std::string& backend);

// The streams the machine played: playout latency chosen, the link spread it
// came from, how late the setpoints were and what ended each (JSON).
std::string streams_json(const MachineCore& core);

// Per axis of the simulated mill: steps lost, the generator's fastest rate
// and the first slip, if any (JSON).
std::string sim_summary_json(const SimMillBackend& sim);
// One line per axis that slipped, for the log; empty when none did.
std::string sim_slip_report(const SimMillBackend& sim);

}  // namespace telemill::machine_site
