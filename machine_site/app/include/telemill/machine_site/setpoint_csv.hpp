#pragma once
// A setpoint stream in a CSV file, played into the inbox as if received: for
// demos and tests without a link. One setpoint per line:
//
//   rx_s,session_id,sequence,source_time_ns,period_ns,x_mm,y_mm,z_mm
//
// rx_s is the receive time in seconds after the start of the run (machine
// clock); a header line and lines starting with '#' are skipped. Parse errors
// throw std::runtime_error("<file>:<line>: <what>"). The values are not
// validated here: that is the machine core's job (so a CSV can hold bad
// setpoints on purpose).

#include <filesystem>
#include <string>
#include <vector>

#include "telemill/core/clock.hpp"
#include "telemill/core/messages.hpp"
#include "telemill/core/ports.hpp"
#include "telemill/machine_site/app.hpp"

namespace telemill::machine_site {

struct TimedSetpoint {
  double rx_s{0.0};
  Setpoint sp{};
};

std::vector<TimedSetpoint> parse_setpoint_csv(const std::string& text, const std::string& source,
                                              std::uint32_t machine_id);
std::vector<TimedSetpoint> load_setpoint_csv(const std::filesystem::path& file, std::uint32_t machine_id);
std::string format_setpoint_csv(const std::vector<TimedSetpoint>& stream);

// Feeds the stream into an inbox from the servo thread, before each cycle.
class CsvReplay final : public CycleHook {
 public:
  CsvReplay(std::vector<TimedSetpoint> stream, MachineInbox& inbox, MonoTime start)
      : stream_(std::move(stream)), inbox_(inbox), start_(start) {}
  void before_cycle(MonoTime now) noexcept override;
  bool done() const noexcept { return next_ >= stream_.size(); }
  // Time of the last setpoint's receipt.
  MonoTime end_time() const noexcept;

 private:
  std::vector<TimedSetpoint> stream_;
  MachineInbox& inbox_;
  MonoTime start_;
  std::size_t next_{0};
};

}  // namespace telemill::machine_site
