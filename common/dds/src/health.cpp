#include "semvs/dds/health.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "semvs/common/log.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/identity.h"
#include "semvs/dds/topics.h"

namespace semvs::dds {

const char* ToString(msg::HealthLevel level) {
  switch (level) {
    case msg::HEALTH_STARTING: return "starting";
    case msg::HEALTH_OK: return "ok";
    case msg::HEALTH_DEGRADED: return "degraded";
    case msg::HEALTH_ERROR: return "error";
    case msg::HEALTH_STOPPING: return "stopping";
  }
  return "?";
}

const char* ToString(msg::LifecycleState state) {
  switch (state) {
    case msg::LIFECYCLE_UNCONFIGURED: return "unconfigured";
    case msg::LIFECYCLE_INACTIVE: return "inactive";
    case msg::LIFECYCLE_ACTIVE: return "active";
    case msg::LIFECYCLE_FINALIZED: return "finalized";
  }
  return "?";
}

namespace {
// The health profile's liveliness lease (writer or reader side); 1 s when infinite.
std::chrono::nanoseconds LeaseOf(const fdds::LivelinessQosPolicy& l) {
  if (l.lease_duration == eprosima::fastrtps::c_TimeInfinite) return std::chrono::seconds(1);
  return std::chrono::seconds(l.lease_duration.seconds) + std::chrono::nanoseconds(l.lease_duration.nanosec);
}
// A quarter of the writer's liveliness lease.
std::chrono::nanoseconds AssertPeriod(fdds::DataWriter* w) {
  return std::max<std::chrono::nanoseconds>(LeaseOf(w->get_qos().liveliness()) / 4, std::chrono::milliseconds(10));
}
}  // namespace

HealthPublisher::HealthPublisher(Participant& p, std::string service)
    : service_(std::move(service)), writer_(p, topics::kHealth, qos::kHealth) {
  asserter_ = std::thread([this, period = AssertPeriod(writer_.raw())] { AssertLoop(period); });
}

HealthPublisher::~HealthPublisher() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (asserter_.joinable()) asserter_.join();
}

void HealthPublisher::AssertLoop(std::chrono::nanoseconds period) {
  std::unique_lock<std::mutex> lock(mu_);
  while (!cv_.wait_for(lock, period, [this] { return stop_; })) {
    if (!last_) continue;  // nothing said yet: the service is not up
    last_->header().stamp(NowTime());
    last_->header().seq(++seq_);
    writer_.Write(*last_);
  }
}

void HealthPublisher::Publish(msg::LifecycleState lifecycle, msg::HealthLevel level, const std::string& message) {
  msg::Health h;
  h.service(service_);
  h.header().frame_id("");
  h.lifecycle(lifecycle);
  h.level(level);
  h.message(message);
  h.pid(static_cast<uint32_t>(::getpid()));
  char host[64] = {0};
  ::gethostname(host, sizeof host - 1);
  h.host(host);
  std::lock_guard<std::mutex> lock(mu_);
  h.header().stamp(NowTime());
  h.header().seq(++seq_);
  writer_.Write(h);
  last_ = h;
}

namespace {
std::string HandleKey(const fdds::InstanceHandle_t& h) {
  std::string out;
  char buf[3];
  for (size_t i = 0; i < 16; ++i) {
    std::snprintf(buf, sizeof buf, "%02x", static_cast<unsigned>(h.value[i]));
    out += buf;
  }
  return out;
}
}  // namespace

HealthMonitor::HealthMonitor(Participant& p) : participant_(p) {
  listener_.owner = this;
  topic_ = p.TopicFor<msg::Health>(topics::kHealth);
  fdds::StatusMask mask = fdds::StatusMask::data_available();
  mask << fdds::StatusMask::liveliness_changed();
  reader_ = p.subscriber()->create_datareader_with_profile(topic_, qos::kHealth, &listener_, mask);
  if (!reader_) ThrowEntityError(p, "data reader", topics::kHealth, qos::kHealth);
  silent_lease_ = LeaseOf(reader_->get_qos().liveliness());
}

HealthMonitor::~HealthMonitor() {
  if (reader_) {
    reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);
  }
}

void HealthMonitor::Update(fdds::DataReader* r) {
  msg::Health h;
  SampleInfo info;
  std::lock_guard<std::mutex> lock(mu_);
  while (r->take_next_sample(&h, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) {
      const std::string writer = WriterPrefixOf(info.publication_handle);
      const std::string name = h.service().to_string();
      if (!Admit(h, writer)) {
        candidates_[name] = Candidate{writer, HandleKey(info.publication_handle), h};
        continue;
      }
      Accept(h, writer);
      service_of_writer_[HandleKey(info.publication_handle)] = name;
    } else {
      // Instance disposed or its writers are gone: the service is not alive.
      for (auto& [name, s] : services_) {
        msg::Health key;
        key.service(name);
        if (r->lookup_instance(&key) == info.instance_handle && s.alive) LostWriter(name);
      }
    }
  }
  ++generation_;
  cv_.notify_all();
}

// May `writer` speak for `name`? Only a participant announced as
// "semvs-<service>", and while the bound writer lives only that one (mu_ held).
bool HealthMonitor::Allowed(const std::string& name, const std::string& writer, std::string* why) {
  const std::string announced = participant_.DiscoveredName(writer);
  auto it = services_.find(name);
  if (announced != "semvs-" + name)
    *why = "health for '" + name + "' from participant " + writer + " announced as '" + announced +
           "', not 'semvs-" + name + "': ignored";
  else if (it != services_.end() && it->second.alive && !it->second.writer.empty() && it->second.writer != writer &&
           !participant_.DiscoveredName(it->second.writer).empty())
    *why = "two writers claim '" + name + "': bound to " + it->second.writer + ", refused " + writer;
  else
    return true;
  return false;
}

// Allowed, and counts / names a refusal.
bool HealthMonitor::Admit(const msg::Health& h, const std::string& writer) {
  const std::string name = h.service().to_string();
  std::string why;
  if (Allowed(name, writer, &why)) return true;
  ++ignored_;
  auto it = services_.find(name);
  if (it != services_.end()) {
    ++it->second.ignored;
    if (it->second.refused != why) spdlog::warn("health monitor: {}", why);
    it->second.refused = why;
  } else if (ignored_ == 1 || ignored_ % 100 == 0) {
    spdlog::warn("health monitor: {} ({} ignored so far)", why, ignored_);
  }
  return false;
}

// A candidate refused only because its participant's discovery data had not
// arrived yet is bound as soon as it has (mu_ held; called on every query).
void HealthMonitor::RetryCandidates() {
  // A bound writer whose participant has left discovery (its lease ran out or
  // it was deleted) is lost even when its liveliness change was not seen:
  // its name was known when it was bound, so an unknown name now means gone.
  for (auto& [name, s] : services_)
    if (s.alive && !s.writer.empty() && s.writer != participant_.guid_prefix() &&
        participant_.DiscoveredName(s.writer).empty())
      LostWriter(name);
  // A bound writer silent for a lease is lost: HealthPublisher says its
  // health again every quarter lease (liveliness from Fast DDS 2.9 alone
  // came only at the participant lease, see health.h).
  const auto now = Clock::now();
  for (auto& [name, s] : services_)
    if (s.alive && !s.writer.empty() && now - s.updated > silent_lease_) {
      spdlog::info("health monitor: '{}' silent for {:.2f} s: lost", name,
                   std::chrono::duration<double>(now - s.updated).count());
      LostWriter(name);
    }
  for (auto it = candidates_.begin(); it != candidates_.end();) {
    std::string why;
    const std::string name = it->first;
    const Candidate cand = it->second;
    ++it;
    if (!Allowed(name, cand.writer, &why)) continue;
    Accept(cand.last, cand.writer);  // erases the candidate
    service_of_writer_[cand.handle] = name;
    ++generation_;
    cv_.notify_all();
  }
}

void HealthMonitor::Accept(const msg::Health& h, const std::string& writer) {
  const std::string name = h.service().to_string();
  auto& s = services_[name];
  if (!s.writer.empty() && s.writer != writer)
    spdlog::info("health monitor: '{}' rebound from {} to {}", name, s.writer, writer);
  else if (!s.writer.empty() && !s.alive)
    spdlog::info("health monitor: '{}' back (writer {})", name, writer);
  s.last = h;
  s.alive = true;
  s.updated = Clock::now();
  s.writer = writer;
  candidates_.erase(name);
}

// The bound writer of `service` is gone: a waiting candidate (a restarted
// service heard before the old lease ran out) binds now.
void HealthMonitor::LostWriter(const std::string& service) {
  services_[service].alive = false;
  auto c = candidates_.find(service);
  if (c == candidates_.end()) return;
  const Candidate cand = c->second;
  std::string why;
  if (!Allowed(service, cand.writer, &why)) return;
  Accept(cand.last, cand.writer);
  service_of_writer_[cand.handle] = service;
}

void HealthMonitor::Listener::on_data_available(fdds::DataReader* r) { owner->Update(r); }

void HealthMonitor::Listener::on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) {
  std::lock_guard<std::mutex> lock(owner->mu_);
  const std::string key = HandleKey(s.last_publication_handle);
  auto it = owner->service_of_writer_.find(key);
  if (it != owner->service_of_writer_.end()) {
    ServiceHealth& sh = owner->services_[it->second];
    // Only the bound writer's liveliness speaks for the service (an old,
    // replaced writer's late loss must not mark its successor dead).
    const bool bound = sh.writer == WriterPrefixOf(s.last_publication_handle);
    // Regained liveliness alone does not make it alive again: its next
    // health sample does (within a quarter lease). Marking it alive here
    // left `updated` at the sample before the fault, so the silent-lease
    // check lost it again at once.
    if (bound && (s.not_alive_count_change > 0 || s.alive_count_change < 0)) owner->LostWriter(it->second);
  }
  ++owner->generation_;
  owner->cv_.notify_all();
}

std::map<std::string, ServiceHealth> HealthMonitor::Snapshot() {
  std::lock_guard<std::mutex> lock(mu_);
  RetryCandidates();
  return services_;
}

// Why `service` is not healthy ("" when it is: alive, active, OK or
// DEGRADED); mu_ held.
std::string HealthMonitor::WhyNotHealthyLocked(const std::string& service) {
  RetryCandidates();
  auto it = services_.find(service);
  if (it == services_.end() || !it->second.alive) return "disappeared";
  const msg::Health& h = it->second.last;
  if (h.lifecycle() != msg::LIFECYCLE_ACTIVE) return std::string("is ") + ToString(h.lifecycle());
  if (h.level() == msg::HEALTH_OK || h.level() == msg::HEALTH_DEGRADED) return "";
  return std::string("reports ") + ToString(h.level()) + ": " + h.message();
}

bool HealthMonitor::IsHealthy(const std::string& service) { return WhyNotHealthy(service).empty(); }

std::string HealthMonitor::WhyNotHealthy(const std::string& service) {
  std::lock_guard<std::mutex> lock(mu_);
  return WhyNotHealthyLocked(service);
}

bool HealthMonitor::WaitHealthy(const std::string& service, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  const auto deadline = Clock::now() + timeout;
  const auto healthy = [&] { return WhyNotHealthyLocked(service).empty(); };
  // Re-checked every 100 ms too: a candidate may become bindable, or a
  // writer fall silent, without an event.
  while (!healthy()) {
    if (Clock::now() >= deadline) return false;
    cv_.wait_for(lock, std::min<std::chrono::nanoseconds>(std::chrono::milliseconds(100), deadline - Clock::now()));
  }
  return true;
}

bool HealthMonitor::WaitGone(const std::string& service, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  const auto deadline = Clock::now() + timeout;
  const auto gone = [&] {
    RetryCandidates();
    auto it = services_.find(service);
    return it != services_.end() && !it->second.alive;
  };
  // Re-checked every 50 ms: a silent writer is lost without an event.
  while (!gone()) {
    if (Clock::now() >= deadline) return false;
    cv_.wait_for(lock, std::min<std::chrono::nanoseconds>(std::chrono::milliseconds(50), deadline - Clock::now()));
  }
  return true;
}

}  // namespace semvs::dds

namespace semvs::dds {
bool HealthMonitor::WaitForChange(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  const uint64_t seen = generation_;
  return cv_.wait_for(lock, timeout, [&] { return generation_ != seen; });
}

std::string HealthMonitor::BoundWriter(const std::string& service) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!candidates_.empty()) RetryCandidates();
  auto it = services_.find(service);
  return it == services_.end() ? std::string() : it->second.writer;
}

bool HealthMonitor::MaySpeakFor(const std::string& service, const std::string& writer) {
  if (participant_.DiscoveredName(writer) != "semvs-" + service) return false;
  std::lock_guard<std::mutex> lock(mu_);
  auto it = services_.find(service);
  return it == services_.end() || !it->second.alive || it->second.writer.empty() || it->second.writer == writer;
}

uint64_t HealthMonitor::ignored_samples() {
  std::lock_guard<std::mutex> lock(mu_);
  return ignored_;
}
}  // namespace semvs::dds
