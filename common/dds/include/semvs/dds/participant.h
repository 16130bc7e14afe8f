#pragma once
// RAII wrappers over Fast DDS entities. A Participant loads the QoS library
// (deploy/qos/semvs_qos.xml) once per process and creates typed writers and
// readers by QoS profile name. Writers and readers must be destroyed before
// the Participant that made them (declare them after it).
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "semvs/common/status.h"
#include "semvs/dds/safe_type.h"
#include "semvs/dds/types.h"

namespace semvs::dds {

namespace fdds = eprosima::fastdds::dds;
using SampleInfo = fdds::SampleInfo;
using Clock = std::chrono::steady_clock;

// Path of the QoS library: $SEMVS_QOS_FILE, else <source root>/deploy/qos/semvs_qos.xml.
std::string QosFilePath();

// DDS-Security directory from $SEMVS_SECURITY ("" = security off).
std::string DefaultSecurityDir();
// Identity of operator tools from $SEMVS_IDENTITY, else "cli" (services use their name).
std::string DefaultIdentity();

struct ParticipantOptions {
  uint32_t domain_id = 0;             // default: $SEMVS_DOMAIN or 0
  std::string profile = "semvs_loopback";
  std::string name = "semvs";
  // DDS-Security (docs/security.md): with a directory made by `semvs security
  // init`, the participant authenticates as `identity` (PKI-DH), is bound by
  // its signed permissions, and encrypts (AES-GCM) as the governance says.
  // Any profile works secured; "" leaves security off.
  std::string security_dir = DefaultSecurityDir();
  std::string identity = DefaultIdentity();
  // The participant lease this participant announces, at most (s); 0 keeps
  // the profile's. Services (ServiceMain) and the zero-copy participants keep
  // the profile's 10 s, longer than a hang they recover from; everything else
  // — CLIs, tools, the console, tests — is a client that announces 3 s, so
  // the stage unmatches a dead client commander within 3 s even when Fast
  // DDS 2.9 misses its writer's liveliness loss (several command writers).
  double client_lease_s = 3.0;

  bool IsValid(std::string* why) const;
};

// Domain id from $SEMVS_DOMAIN (0 when unset); throws InputError when malformed.
uint32_t DefaultDomainId();

// Counts matched remote endpoints and lets callers wait for a count.
class MatchCounter {
 public:
  void Set(int count, int alive_delta = 0);
  // Set, and keeps which remote endpoints are matched: the status's last
  // handle, added or removed by the sign of its count change.
  void Update(int count, int change, const eprosima::fastrtps::rtps::InstanceHandle_t& last);
  int count() const;
  bool WaitFor(int at_least, std::chrono::milliseconds timeout) const;
  // Waits until a remote endpoint whose participant (hex GUID prefix)
  // `accept` holds for is matched.
  bool WaitForPeer(const std::function<bool(const std::string&)>& accept, std::chrono::milliseconds timeout) const;

 private:
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  int count_ = 0;
  std::multiset<std::string> peers_;  // hex GUID prefix of each matched remote endpoint
};

class Participant;

template <typename T>
class Writer {
 public:
  Writer(Participant& p, const std::string& topic, const std::string& qos_profile);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // False when the middleware refused the sample (e.g. history full).
  bool Write(const T& sample) { return writer_->write(const_cast<T*>(&sample)); }
  int matched() const { return matches_.count(); }
  bool WaitForMatch(int at_least, std::chrono::milliseconds timeout) const {
    return matches_.WaitFor(at_least, timeout);
  }
  // Waits until a reader of a participant `accept` holds for is matched.
  bool WaitForPeer(const std::function<bool(const std::string&)>& accept, std::chrono::milliseconds timeout) const {
    return matches_.WaitForPeer(accept, timeout);
  }
  // Blocks until reliable samples are acknowledged (or timeout).
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout);
  fdds::DataWriter* raw() { return writer_; }
  const std::string& topic() const { return topic_; }

 private:
  struct Listener : fdds::DataWriterListener {
    MatchCounter* m;
    void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
      m->Update(s.current_count, s.current_count_change, s.last_subscription_handle);
    }
  };
  Participant& participant_;
  std::string topic_;
  MatchCounter matches_;
  Listener listener_;
  fdds::DataWriter* writer_ = nullptr;
};

// Liveliness of matched writers, as the reader sees it.
struct LivelinessInfo {
  int alive = 0;
  int not_alive = 0;
  uint64_t changes = 0;
};

template <typename T>
class Reader {
 public:
  Reader(Participant& p, const std::string& topic, const std::string& qos_profile);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // Takes the next sample (valid or not); false when none is left.
  bool TakeNext(T* sample, SampleInfo* info) {
    return reader_->take_next_sample(sample, info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  // Waits until a valid sample arrives or the timeout passes.
  bool WaitTake(T* sample, std::chrono::milliseconds timeout, SampleInfo* info = nullptr);
  int matched() const { return matches_.count(); }
  bool WaitForMatch(int at_least, std::chrono::milliseconds timeout) const {
    return matches_.WaitFor(at_least, timeout);
  }
  // Waits until a writer of a participant `accept` holds for is matched.
  bool WaitForPeer(const std::function<bool(const std::string&)>& accept, std::chrono::milliseconds timeout) const {
    return matches_.WaitForPeer(accept, timeout);
  }
  LivelinessInfo liveliness() const {
    std::lock_guard<std::mutex> lock(live_mu_);
    return live_;
  }
  fdds::StatusCondition& condition() { return reader_->get_statuscondition(); }
  fdds::DataReader* raw() { return reader_; }
  const std::string& topic() const { return topic_; }

 private:
  struct Listener : fdds::DataReaderListener {
    Reader* owner;
    void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
      owner->matches_.Update(s.current_count, s.current_count_change, s.last_publication_handle);
    }
    void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
      std::lock_guard<std::mutex> lock(owner->live_mu_);
      owner->live_.alive = s.alive_count;
      owner->live_.not_alive = s.not_alive_count;
      ++owner->live_.changes;
    }
  };
  Participant& participant_;
  std::string topic_;
  MatchCounter matches_;
  mutable std::mutex live_mu_;
  LivelinessInfo live_;
  Listener listener_;
  fdds::DataReader* reader_ = nullptr;
};

class Participant {
 public:
  // Throws InputError for invalid options or an unknown profile, and
  // std::runtime_error when the middleware cannot create the participant.
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  template <typename T>
  std::unique_ptr<Writer<T>> MakeWriter(const std::string& topic, const std::string& qos_profile) {
    return std::make_unique<Writer<T>>(*this, topic, qos_profile);
  }
  template <typename T>
  std::unique_ptr<Reader<T>> MakeReader(const std::string& topic, const std::string& qos_profile) {
    return std::make_unique<Reader<T>>(*this, topic, qos_profile);
  }

  // Hex GUID prefix of this participant: the requester id in requests.
  const std::string& guid_prefix() const { return guid_prefix_; }
  // The name a remote participant announced in discovery ("" when unknown or
  // gone), by its hex GUID prefix. The health monitor binds a service only to
  // a participant named "semvs-<service>" (writer_binding.h).
  std::string DiscoveredName(const std::string& hex_prefix) const;
  // A requester-qualified request id: a 21-bit hash of this participant's
  // GUID prefix above a 32-bit counter shared by every client of the
  // participant (below 2^53, exact in JSON). A frame's request id thus names
  // its requester: two clients grabbing at once do not take each other's
  // frames (they would also need equal hashes, 1 in 2^21, and equal counters).
  uint64_t NextRequestId();
  const ParticipantOptions& options() const { return options_; }
  fdds::DomainParticipant* raw() { return participant_; }

  // Internal: used by Writer/Reader.
  template <typename T>
  fdds::Topic* TopicFor(const std::string& name) {
    using PS = typename TypeSupportOf<T>::type;
    return GetOrCreateTopic(name, fdds::TypeSupport(new SafeTypeSupport<PS>()));  // deserialize never throws
  }
  fdds::Publisher* publisher() { return publisher_; }
  fdds::Subscriber* subscriber() { return subscriber_; }

 private:
  fdds::Topic* GetOrCreateTopic(const std::string& name, fdds::TypeSupport type);

  struct DiscoveryListener : fdds::DomainParticipantListener {
    Participant* owner = nullptr;
    void on_participant_discovery(fdds::DomainParticipant*,
                                  eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  };

  ParticipantOptions options_;
  std::string guid_prefix_;
  uint32_t request_id_high_ = 0;
  std::atomic<uint32_t> request_counter_{0};
  mutable std::mutex names_mu_;
  std::map<std::string, std::string> names_;  // hex prefix -> announced name
  DiscoveryListener discovery_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::mutex topics_mu_;
  std::map<std::string, fdds::Topic*> topics_;
};

// ---- template implementations ----
[[noreturn]] void ThrowEntityError(const std::string& what, const std::string& topic, const std::string& profile);
// The same, and when `p` is secured and its permissions do not allow the topic, says so (naming the file).
[[noreturn]] void ThrowEntityError(const Participant& p, const std::string& what, const std::string& topic,
                                   const std::string& profile);

template <typename T>
Writer<T>::Writer(Participant& p, const std::string& topic, const std::string& qos_profile)
    : participant_(p), topic_(topic) {
  listener_.m = &matches_;
  fdds::Topic* t = p.TopicFor<T>(topic);
  writer_ = p.publisher()->create_datawriter_with_profile(t, qos_profile, &listener_,
                                                          fdds::StatusMask::publication_matched());
  if (!writer_) ThrowEntityError(p, "data writer", topic, qos_profile);
}

template <typename T>
Writer<T>::~Writer() {
  if (writer_) {
    writer_->set_listener(nullptr);
    participant_.publisher()->delete_datawriter(writer_);
  }
}

template <typename T>
bool Writer<T>::WaitForAcknowledgments(std::chrono::milliseconds timeout) {
  const auto ms = timeout.count();
  return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(
             static_cast<int32_t>(ms / 1000), static_cast<uint32_t>((ms % 1000) * 1000000))) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
}

template <typename T>
Reader<T>::Reader(Participant& p, const std::string& topic, const std::string& qos_profile)
    : participant_(p), topic_(topic) {
  listener_.owner = this;
  fdds::Topic* t = p.TopicFor<T>(topic);
  // The listener takes only match/liveliness events; data_available stays on
  // the status condition so a WaitSet (Dispatcher) can serve it.
  fdds::StatusMask mask = fdds::StatusMask::subscription_matched();
  mask << fdds::StatusMask::liveliness_changed();
  reader_ = p.subscriber()->create_datareader_with_profile(t, qos_profile, &listener_, mask);
  if (!reader_) ThrowEntityError(p, "data reader", topic, qos_profile);
  reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
}

template <typename T>
Reader<T>::~Reader() {
  if (reader_) {
    reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);
  }
}

template <typename T>
bool Reader<T>::WaitTake(T* sample, std::chrono::milliseconds timeout, SampleInfo* info) {
  SampleInfo local;
  SampleInfo* si = info ? info : &local;
  const auto deadline = Clock::now() + timeout;
  while (true) {
    while (TakeNext(sample, si))
      if (si->valid_data) return true;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    // Wait on the reader's own condition (no polling sleep).
    eprosima::fastrtps::Duration_t d(static_cast<int32_t>(left.count() / 1000),
                                     static_cast<uint32_t>((left.count() % 1000) * 1000000));
    reader_->wait_for_unread_message(d);
  }
}

}  // namespace semvs::dds
