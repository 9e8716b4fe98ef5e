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

namespace telemill {

// What a transport delivers into each half. Called from the transport's own
// thread(s): implementations hand the message to their loop without locks.
class MachineInbox {
 public:
  virtual ~MachineInbox() = default;
  // rx_time is the machine site's own clock at receipt.
  virtual void on_setpoint(const Setpoint& sp, MonoTime rx_time) noexcept = 0;
  virtual void on_command(const Command& cmd, MonoTime rx_time) noexcept = 0;
  // The operator station's heartbeat/liveliness changed.
  virtual void on_peer_alive(bool alive, MonoTime at) noexcept = 0;
  // The link as measured, about once a second (a transport that measures nothing never calls it).
  virtual void on_link_quality(const LinkQuality&) noexcept {}
};

class StationInbox {
 public:
  virtual ~StationInbox() = default;
  virtual void on_status(const MachineStatus& st, MonoTime rx_time) noexcept = 0;
  virtual void on_ack(const CommandAck& ack, MonoTime rx_time) noexcept = 0;
  virtual void on_peer_alive(bool alive, MonoTime at) noexcept = 0;
};

}  // namespace telemill
