#pragma once
// A writer of arbitrary bytes as the payload of a topic of a generated type:
// the DDS fuzz peer's malformed samples, and the tests of what a reader does
// with them. The type support has the generated one's name (and keyedness),
// so readers of that topic match it and must fail deserialisation cleanly.
#include <cstring>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "semvs/dds/participant.h"

namespace semvs::fuzz {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

struct Blob {
  std::vector<uint8_t> bytes;
};

// A type support with the name (and keyedness) of a generated one that
// writes a Blob's bytes as the payload, whatever they are.
class RawType : public fdds::TopicDataType {
 public:
  explicit RawType(const fdds::TopicDataType& real) {
    setName(real.getName());
    m_typeSize = real.m_typeSize + 1024;
    m_isGetKeyDefined = real.m_isGetKeyDefined;
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto& b = static_cast<Blob*>(data)->bytes;
    if (b.size() > payload->max_size) return false;
    if (!b.empty()) std::memcpy(payload->data, b.data(), b.size());
    payload->length = static_cast<uint32_t>(b.size());
    payload->encapsulation = (b.size() > 1 && b[1] == 0) ? CDR_BE : CDR_LE;
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    static_cast<Blob*>(data)->bytes.assign(payload->data, payload->data + payload->length);
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<uint32_t>(static_cast<Blob*>(data)->bytes.size()); };
  }
  void* createData() override { return new Blob(); }
  void deleteData(void* data) override { delete static_cast<Blob*>(data); }
  bool getKey(void* data, rtps::InstanceHandle_t* handle, bool) override {
    if (!m_isGetKeyDefined) return false;
    // Any 16 bytes: the key hash of no real instance, or of one.
    const auto& b = static_cast<Blob*>(data)->bytes;
    for (size_t i = 0; i < 16; ++i) handle->value[i] = i < b.size() ? b[b.size() - 1 - i] : 0;
    return true;
  }
};

class RawWriter {
 public:
  template <typename T>
  static std::unique_ptr<RawWriter> Make(dds::Participant& p, const std::string& topic, const std::string& qos) {
    typename dds::TypeSupportOf<T>::type real;
    fdds::TypeSupport type(new RawType(real));
    if (p.raw()->find_type(type.get_type_name()).empty()) type.register_type(p.raw());
    auto w = std::make_unique<RawWriter>();
    w->topic_ = p.raw()->create_topic(topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (!w->topic_) throw std::runtime_error("fuzz: cannot create raw topic " + topic);
    w->writer_ = p.publisher()->create_datawriter_with_profile(w->topic_, qos);
    if (!w->writer_) throw std::runtime_error("fuzz: cannot create raw writer on " + topic);
    w->p_ = &p;
    return w;
  }
  ~RawWriter() {
    if (writer_) p_->publisher()->delete_datawriter(writer_);
    if (topic_) p_->raw()->delete_topic(topic_);
  }
  bool Write(std::vector<uint8_t> bytes) {
    Blob b{std::move(bytes)};
    return writer_->write(&b);
  }

 private:
  dds::Participant* p_ = nullptr;
  fdds::Topic* topic_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
};

}  // namespace semvs::fuzz
