#pragma once
// The demo's one summary, merged from what each process wrote at exit: the
// operator station (loops, force, what it sent) and the machine site (what it
// received and executed, steps, violations, link latency as it measured it).

#include <chrono>
#include <filesystem>
#include <string>

namespace telemill::demo {

struct SummaryInputs {
  std::chrono::nanoseconds delay{0};
  std::chrono::nanoseconds duration{0};
  std::filesystem::path station_file;
  std::filesystem::path machine_file;        // the machine that ran last
  std::filesystem::path first_machine_file;  // the first incarnation, when it was restarted
  int station_exit{0};
  int machine_exit{0};
  std::string fault;  // "", "machine" or "operator"
  bool restarted{false};
  double kill_mono_s{-1.0};  // CLOCK_MONOTONIC of the fault, when there was one
};

struct Summary {
  std::string json;   // the fields documented in docs/link.md, "Demo summary"
  std::string human;  // a few lines for a person
  bool ok{false};     // nothing lost, nothing violated, both processes ended well
};

// Throws std::runtime_error naming a missing or unreadable file.
Summary merge(const SummaryInputs& in);

}  // namespace telemill::demo
