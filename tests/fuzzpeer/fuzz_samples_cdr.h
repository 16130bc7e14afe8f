#pragma once
// Template part of fuzz_samples.h: CDR round trips through the generated
// Fast DDS type support.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <exception>

#include "semvs/dds/safe_type.h"

namespace semvs::fuzz {

template <typename T>
std::vector<uint8_t> Serialize(const T& sample) {
  typename dds::TypeSupportOf<T>::type ps;
  T copy = sample;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(ps.getSerializedSizeProvider(&copy)());
  if (!ps.serialize(&copy, &payload)) return {};
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

template <typename T>
bool Deserialize(const std::vector<uint8_t>& bytes, T* out, bool* unsafe) {
  *unsafe = false;
  typename dds::TypeSupportOf<T>::type ps;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  if (!bytes.empty()) std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  if (!dds::PayloadFits<T>(payload)) {  // the generated code would allocate what it claims
    *unsafe = true;
    return false;
  }
  try {
    return ps.deserialize(&payload, out);
  } catch (const std::exception&) {  // fastcdr's exceptions derive from it
    *unsafe = true;
  }
  return false;
}

}  // namespace semvs::fuzz
