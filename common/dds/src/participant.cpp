#include "semvs/dds/participant.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "semvs/common/check.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/identity.h"
#include "semvs/security/documents.h"
#include "semvs/security/pki.h"

namespace semvs::dds {

using eprosima::fastrtps::types::ReturnCode_t;

std::string QosFilePath() {
  if (const char* env = std::getenv("SEMVS_QOS_FILE"); env && *env) return env;
  return SourceRoot() + "/deploy/qos/semvs_qos.xml";
}

std::string DefaultSecurityDir() {
  const char* env = std::getenv("SEMVS_SECURITY");
  return env ? env : "";
}

std::string DefaultIdentity() {
  const char* env = std::getenv("SEMVS_IDENTITY");
  return env && *env ? env : "cli";
}

uint32_t DefaultDomainId() {
  const char* env = std::getenv("SEMVS_DOMAIN");
  if (!env || !*env) return 0;
  char* end = nullptr;
  const long v = std::strtol(env, &end, 10);
  SEMVS_THROW_UNLESS(end && *end == '\0' && v >= 0 && v <= 232,
                     "SEMVS_DOMAIN must be an integer in [0, 232], got '" << env << "'");
  return static_cast<uint32_t>(v);
}

bool ParticipantOptions::IsValid(std::string* why) const {
  if (domain_id > 232) {
    if (why) *why = "domain id must be in [0, 232], got " + std::to_string(domain_id);
    return false;
  }
  if (profile.empty()) {
    if (why) *why = "participant profile must not be empty";
    return false;
  }
  if (!(client_lease_s == 0 || (client_lease_s >= 1 && client_lease_s <= 3600))) {
    if (why) *why = "client lease must be 0 (the profile's) or in [1, 3600] s, got " + std::to_string(client_lease_s);
    return false;
  }
  if (!security_dir.empty() && identity.empty()) {
    if (why) *why = "a secured participant needs an identity (--identity / $SEMVS_IDENTITY)";
    return false;
  }
  return true;
}

void MatchCounter::Set(int count, int) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    count_ = count;
  }
  cv_.notify_all();
}

void MatchCounter::Update(int count, int change, const eprosima::fastrtps::rtps::InstanceHandle_t& last) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    count_ = count;
    const std::string peer = WriterPrefixOf(last);
    for (int i = 0; i < change; ++i) peers_.insert(peer);
    for (int i = 0; i > change; --i)
      if (auto it = peers_.find(peer); it != peers_.end()) peers_.erase(it);
  }
  cv_.notify_all();
}

bool MatchCounter::WaitForPeer(const std::function<bool(const std::string&)>& accept,
                               std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] { return std::any_of(peers_.begin(), peers_.end(), accept); });
}

int MatchCounter::count() const {
  std::lock_guard<std::mutex> lock(mu_);
  return count_;
}

bool MatchCounter::WaitFor(int at_least, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] { return count_ >= at_least; });
}

namespace {

// Loads the QoS library once per process.
void LoadQosLibrary() {
  static std::once_flag once;
  static std::string error;
  std::call_once(once, [] {
    const std::string path = QosFilePath();
    if (!std::filesystem::exists(path)) {
      error = "QoS library not found: " + path + " (set SEMVS_ROOT or SEMVS_QOS_FILE)";
      return;
    }
    if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK)
      error = "cannot load QoS library " + path;
  });
  SEMVS_THROW_UNLESS(error.empty(), error);
}


// Turns DDS-Security on: the builtin PKI-DH, Access-Permissions and
// AES-GCM-GMAC plugins, fed with files checked first (a missing, expired or
// foreign certificate or a tampered document is refused here, naming the file).
void AddSecurity(const ParticipantOptions& o, fdds::DomainParticipantQos* qos) {
  const auto f = security::VerifyIdentity(o.security_dir, o.identity);
  auto& props = qos->properties().properties();
  const auto add = [&](const std::string& k, const std::string& v) { props.emplace_back(k, v); };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + f.identity_ca);
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + f.certificate);
  add("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + f.private_key);
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", "file://" + f.permissions_ca);
  add("dds.sec.access.builtin.Access-Permissions.governance", "file://" + f.governance);
  add("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + f.permissions);
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

std::string ReadFileText(const std::string& path) {
  std::string s;
  if (FILE* f = std::fopen(path.c_str(), "r")) {
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
    std::fclose(f);
  }
  return s;
}

}  // namespace

void ThrowEntityError(const Participant& p, const std::string& what, const std::string& topic,
                      const std::string& profile) {
  const auto& o = p.options();
  if (!o.security_dir.empty()) {
    const auto files = security::FilesOf(o.security_dir, o.identity);
    const bool publish = what == "data writer";
    const auto allowed = security::PermittedTopics(ReadFileText(files.permissions_xml), publish);
    if (std::find(allowed.begin(), allowed.end(), topic) == allowed.end())
      throw std::runtime_error("refused: identity '" + o.identity + "' may not " +
                               (publish ? "publish" : "subscribe to") + " '" + topic + "' (permissions " +
                               files.permissions + "; roles in docs/security.md)");
  }
  ThrowEntityError(what, topic, profile);
}

void ThrowEntityError(const std::string& what, const std::string& topic, const std::string& profile) {
  throw std::runtime_error("cannot create " + what + " on '" + topic + "' with QoS profile '" + profile +
                           "' (unknown profile in " + QosFilePath() + "?)");
}

Participant::Participant(const ParticipantOptions& options) : options_(options) {
  std::string why;
  SEMVS_THROW_UNLESS(options.IsValid(&why), why);
  LoadQosLibrary();
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  SEMVS_THROW_UNLESS(factory->get_participant_qos_from_profile(options.profile, qos) == ReturnCode_t::RETCODE_OK,
                     "unknown participant profile '" << options.profile << "' in " << QosFilePath());
  qos.name(options.name);
  if (options.client_lease_s > 0) {
    auto& d = qos.wire_protocol().builtin.discovery_config;
    const eprosima::fastrtps::Duration_t lease(options.client_lease_s);
    if (d.leaseDuration > lease) {
      d.leaseDuration = lease;
      const eprosima::fastrtps::Duration_t third(options.client_lease_s / 3);
      if (d.leaseDuration_announcementperiod > third) d.leaseDuration_announcementperiod = third;
    }
  }
  if (!options.security_dir.empty()) AddSecurity(options, &qos);
  discovery_.owner = this;
  participant_ = factory->create_participant(options.domain_id, qos, &discovery_, fdds::StatusMask::none());
  if (!participant_)
    throw std::runtime_error("cannot create DDS participant on domain " + std::to_string(options.domain_id) +
                             " with profile " + options.profile +
                             (options.security_dir.empty() ? std::string()
                                                           : " secured as '" + options.identity + "' from " +
                                                                 options.security_dir + " (see the log above)"));
  guid_prefix_ = HexGuidPrefix(participant_->guid().guidPrefix);
  uint32_t h = 2166136261u;  // FNV-1a of the prefix
  for (auto b : participant_->guid().guidPrefix.value) h = (h ^ b) * 16777619u;
  request_id_high_ = h & 0x1fffffu;  // 21 bits: ids stay below 2^53 (exact in JSON / JavaScript)
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) throw std::runtime_error("cannot create DDS publisher/subscriber");
}

Participant::~Participant() {
  if (!participant_) return;
  participant_->set_listener(nullptr);
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::GetOrCreateTopic(const std::string& name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(topics_mu_);
  if (auto it = topics_.find(name); it != topics_.end()) {
    SEMVS_THROW_UNLESS(it->second->get_type_name() == type.get_type_name(),
                       "topic '" << name << "' already has type " << it->second->get_type_name() << ", not "
                                 << type.get_type_name());
    return it->second;
  }
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty()) type.register_type(participant_);
  fdds::Topic* t = participant_->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error("cannot create topic '" + name + "' of type " + type_name);
  topics_[name] = t;
  return t;
}

void Participant::DiscoveryListener::on_participant_discovery(
    fdds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  const std::string prefix = HexGuidPrefix(info.info.m_guid.guidPrefix);
  const std::string name = info.info.m_participantName.to_string();
  // Participants coming and going, in every service's log: a participant
  // dropped at its lease and found again (a hang or a partition longer than
  // the lease) is where a lost rediscovery would show.
  if (info.status == Status::DISCOVERED_PARTICIPANT)
    spdlog::info("discovery: participant '{}' ({}) found", name, prefix);
  else if (info.status == Status::DROPPED_PARTICIPANT)
    spdlog::info("discovery: participant '{}' ({}) dropped: its lease ran out", name, prefix);
  else if (info.status == Status::REMOVED_PARTICIPANT)
    spdlog::debug("discovery: participant '{}' ({}) left", name, prefix);
  std::lock_guard<std::mutex> lock(owner->names_mu_);
  if (info.status == Status::DISCOVERED_PARTICIPANT || info.status == Status::CHANGED_QOS_PARTICIPANT)
    owner->names_[prefix] = name;
  else
    owner->names_.erase(prefix);
}

std::string Participant::DiscoveredName(const std::string& hex_prefix) const {
  if (hex_prefix == guid_prefix_) return options_.name;
  std::lock_guard<std::mutex> lock(names_mu_);
  auto it = names_.find(hex_prefix);
  return it == names_.end() ? std::string() : it->second;
}

uint64_t Participant::NextRequestId() {
  uint32_t low = ++request_counter_;
  if (low == 0) low = ++request_counter_;  // 0 means "streamed" in frames
  return (static_cast<uint64_t>(request_id_high_) << 32) | low;
}

}  // namespace semvs::dds
