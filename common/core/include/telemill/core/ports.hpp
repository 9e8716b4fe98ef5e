#pragma once
// The edges of each half: what a transport (DDS, or an in-process simulated
// link in lock-step tests) implements. The cores call these and know nothing
// about DDS. Calls made from a loop must not block, lock or allocate.

#include "telemill/core/clock.hpp"
#include "telemill/core/messages.hpp"

namespace telemill {

// ---- operator station side ----
class SetpointSink {
 public:
  virtual ~SetpointSink() = default;
  // Called by the analysis loop once per period. Must not block.
  virtual void send_setpoint(const Setpoint& sp) noexcept = 0;
};

class CommandSink {
 public:
  virtual ~CommandSink() = default;
  virtual void send_command(const Command& cmd) noexcept = 0;
};

// ---- machine site side ----
class StatusSink {
 public:
  virtual ~StatusSink() = default;
  virtual void publish_status(const MachineStatus& st) noexcept = 0;
  virtual void publish_ack(const CommandAck& ack) noexcept = 0;
};

}  // namespace telemill
