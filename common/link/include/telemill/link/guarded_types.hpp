#pragma once
// Topic types whose deserialization can never throw into Fast DDS.
//
// The code fastddsgen 2.3 generates for 2.9.1 catches only
// NotEnoughMemoryException while decoding; a byte other than 0/1 in a boolean
// (BadParamException), an unknown encapsulation, or anything else would leave
// the library's receive thread as an exception and end the process. Every
// wire type is fixed size, so a payload whose length is not the encoded size
// (plus at most 3 bytes of RTPS alignment padding: a received payload's length
// is rounded up to a multiple of 4) is refused before decoding; whatever still
// throws is caught.
// Refusals are counted; the reader then simply gets no sample.

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <atomic>
#include <cstdint>

#include "telemill_linkPubSubTypes.h"

namespace telemill::link {

template <class Generated>
class Guarded final : public Generated {
 public:
  using type = typename Generated::type;

  Guarded() : expected_length_(encoded_length()) {}

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    if (payload == nullptr || data == nullptr || payload->data == nullptr || payload->length < expected_length_ ||
        payload->length > expected_length_ + 3) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    try {
      if (Generated::deserialize(payload, data)) return true;
    } catch (...) {
      // fall through: counted and refused like any malformed payload
    }
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override {
    try {
      return Generated::getKey(data, handle, force_md5);
    } catch (...) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
  }

  // Encapsulation header plus the CDR size of the (fixed-size) type.
  static std::uint32_t encoded_length() { return static_cast<std::uint32_t>(type::getCdrSerializedSize(type{})) + 4u; }
  std::uint64_t refused() const noexcept { return refused_.load(std::memory_order_relaxed); }

 private:
  const std::uint32_t expected_length_;
  std::atomic<std::uint64_t> refused_{0};
};

using GuardedSetpointBatchType = Guarded<telemill_idl::SetpointBatchPubSubType>;
using GuardedStatusType = Guarded<telemill_idl::MachineStatusWirePubSubType>;
using GuardedCommandType = Guarded<telemill_idl::CommandWirePubSubType>;
using GuardedAckType = Guarded<telemill_idl::CommandAckWirePubSubType>;
using GuardedHeartbeatType = Guarded<telemill_idl::HeartbeatPubSubType>;

// Decodes one payload the way a reader would: the fuzz target and tests use it.
template <class G>
bool decode_payload(G& t, const std::uint8_t* bytes, std::uint32_t size, typename G::type& out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  if (size > 0) std::copy(bytes, bytes + size, payload.data);
  payload.length = size;
  return t.deserialize(&payload, &out);
}

}  // namespace telemill::link
