#pragma once
// A generated type support whose deserialize never throws (issue 19, found
// by the DDS fuzz peer, tests/fuzzpeer). fastcdr throws BadParamException for
// a payload whose encapsulation kind it does not know (and other malformed
// input) past the generated code, which catches only NotEnoughMemoryException;
// Fast DDS 2.9 deserialises inside DataReader::take() without a catch. One
// malformed sample from any participant thus threw out of the take() of every
// reader of its topic, and the sample stayed in the history: the next take()
// threw again. Here any exception is a failed deserialisation, which Fast DDS
// handles as such (the sample is dropped).
//
// Second: the generated code resizes a sequence of enums to the length the
// payload claims before reading it (primitive sequences are checked against
// the bytes left by fastcdr, enum sequences are not), so a 60-byte
// SupervisorReply claiming 2^32 - 1 stages made every reader allocate and
// zero 16 GiB. PayloadFits<T> checks such lengths against the payload first.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <exception>

#include "semvs/dds/types.h"

namespace semvs::dds {

using eprosima::fastrtps::rtps::SerializedPayload_t;

// False when a SupervisorReply payload claims more `stages` than its bytes hold
// (or is too malformed to tell).
bool SupervisorReplyStagesFit(const SerializedPayload_t& payload);

// Types with a sequence of non-primitive elements check its length here.
template <typename T>
bool PayloadFits(const SerializedPayload_t&) {
  return true;
}
template <>
inline bool PayloadFits<msg::SupervisorReply>(const SerializedPayload_t& payload) {
  return SupervisorReplyStagesFit(payload);
}

template <typename PubSubType>
class SafeTypeSupport : public PubSubType {
 public:
  bool deserialize(SerializedPayload_t* payload, void* data) override {
    if (!PayloadFits<typename PubSubType::type>(*payload)) return false;
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const std::exception&) {  // fastcdr's exceptions derive from it, as does bad_alloc
      return false;
    }
  }
};

}  // namespace semvs::dds
