#pragma once
// The end-of-run summary: final status and counters as JSON.

#include <string>

#include "telemill/core/messages.hpp"
#include "telemill/machine_site/app.hpp"

namespace telemill::machine_site {

std::string summary_json(const MachineStatus& st, const LoopStats& loop, const DriveCycleStats& drive,
                         const std::string& profile, const std::string& backend);

}  // namespace telemill::machine_site
