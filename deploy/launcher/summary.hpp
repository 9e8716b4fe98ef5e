#pragma once
// The demo's one summary, merged from what each process wrote at exit: the
// operator station (loops, force, what it sent) and the machine site (what it
// received and executed, steps, violations, link latency as it measured it),
// and the verdict (docs/link.md, "The loopback demo and its summary").

#include <chrono>
#include <filesystem>
#include <string>

namespace telemill::demo {

// The share of the setpoints sent outside declared stalls and outages that
// the machine must have executed for a run to be OK.
inline constexpr double kExpectedExecutedShare = 0.99;

struct SummaryInputs {
  std::chrono::nanoseconds delay{0};
  std::chrono::nanoseconds jitter{0};
  std::chrono::nanoseconds duration{0};
  std::filesystem::path station_file;
  std::filesystem::path machine_file;        // the machine that ran last
  std::filesystem::path first_machine_file;  // the first incarnation, when it was restarted
  // The stations' analysis.csv (send time and sequence of every setpoint):
  // the one that reported, and the killed one when the operator was killed.
  std::filesystem::path station_recording;
  std::filesystem::path killed_station_recording;
  int station_exit{0};
  int machine_exit{0};
  std::string fault;  // "", "machine" or "operator"
  bool restarted{false};
  // CLOCK_MONOTONIC seconds (the clock of the recordings' t_s); -1 = none.
  double kill_mono_s{-1.0};     // the fault
  double restart_mono_s{-1.0};  // the killed process started again
  // A declared --stall: when each process starts it after its own link
  // opened (AT, FOR), and the span the launcher scheduled it in, for when
  // the machine does not say when its link opened.
  std::chrono::nanoseconds stall_at{0};
  std::chrono::nanoseconds stall_for{0};
  double stall_from_mono_s{-1.0};
  double stall_to_mono_s{-1.0};
};

struct Summary {
  std::string json;   // the fields documented in docs/link.md, "The loopback demo and its summary"
  std::string human;  // a few lines for a person
  bool ok{false};     // the verdict: see docs/link.md
};

// Throws std::runtime_error naming a missing or unreadable file.
Summary merge(const SummaryInputs& in);

}  // namespace telemill::demo
