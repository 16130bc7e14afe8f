#pragma once
// Who wrote a sample, as DDS knows it: the GUID prefix of the writer's
// participant (24 hex digits), taken from the sample's publication handle.
// This is the identity the stage's commander-loss stop, request/reply
// correlation and "which writer do I trust" use — never a string the sender
// fills in itself (a `requester` field can say anything).
#include <fastdds/dds/core/policy/ParameterTypes.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/Guid.h>
#include <fastdds/rtps/common/InstanceHandle.h>

#include <cstdio>
#include <string>

namespace semvs::dds {

inline std::string HexGuidPrefix(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
  std::string out;
  out.reserve(2 * prefix.size);
  char buf[3];
  for (auto b : prefix.value) {
    std::snprintf(buf, sizeof buf, "%02x", static_cast<unsigned>(b));
    out += buf;
  }
  return out;
}

// The writer's participant prefix for a sample's `publication_handle` (or a
// liveliness / matched status's `last_publication_handle`).
inline std::string WriterPrefixOf(const eprosima::fastrtps::rtps::InstanceHandle_t& handle) {
  return HexGuidPrefix(eprosima::fastrtps::rtps::iHandle2GUID(handle).guidPrefix);
}

}  // namespace semvs::dds
