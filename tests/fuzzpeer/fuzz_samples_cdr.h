#pragma once
// Template part of fuzz_samples.h: CDR round trips through the generated
// Fast DDS type support.
#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <exception>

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
bool Deserialize(const std::vector<uint8_t>& bytes, T* out, bool* threw) {
  *threw = false;
  typename dds::TypeSupportOf<T>::type ps;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  if (!bytes.empty()) std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  try {
    return ps.deserialize(&payload, out);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    *threw = true;
  } catch (const std::exception&) {
    *threw = true;
  }
  return false;
}

}  // namespace semvs::fuzz
