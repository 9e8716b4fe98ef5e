// libFuzzer target: arbitrary bytes through the link's receive path, exactly
// as a reader would run it: the guarded decoder of each topic type, then
// validation and conversion to the core types, then (for setpoints) the
// redundancy expansion. Nothing may crash, throw or produce an invalid value.

#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"
#include "telemill/link/redundancy.hpp"

using namespace telemill;
using namespace telemill::link;

namespace {

void require(bool ok) {
  if (!ok) std::abort();
}

void setpoints(const std::uint8_t* d, std::uint32_t n) {
  static GuardedSetpointBatchType t;
  static SequenceFilter filter;
  telemill_idl::SetpointBatch b;
  if (!decode_payload(t, d, n, b)) return;
  if (check_batch(b, 1) != WireError::none) return;
  for (std::size_t i = 0; i < b.count(); ++i) {
    Setpoint sp;
    require(from_wire(b.history()[i], b.machine_id(), b.session_id(), sp) == WireError::none);
    require(sp.p_M.all_finite() && std::isfinite(sp.spindle_rpm) && sp.period_ns > 0);
    std::uint64_t missing = 0;
    (void)filter.accept(telemill::Origin{}, b.session_id(), sp.sequence, missing);
  }
}

template <class G, class Core>
void other(const std::uint8_t* d, std::uint32_t n) {
  static G t;
  typename G::type w;
  if (!decode_payload(t, d, n, w)) return;
  Core c;
  (void)from_wire(w, 1, c);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1 || size > 1u << 16) return 0;
  const auto n = static_cast<std::uint32_t>(size - 1);
  const std::uint8_t* d = data + 1;
  switch (data[0] % 5) {
    case 0: setpoints(d, n); break;
    case 1: other<GuardedStatusType, MachineStatus>(d, n); break;
    case 2: other<GuardedCommandType, Command>(d, n); break;
    case 3: other<GuardedAckType, CommandAck>(d, n); break;
    default: {
      static GuardedHeartbeatType t;
      telemill_idl::Heartbeat h;
      (void)decode_payload(t, d, n, h);
      break;
    }
  }
  return 0;
}
