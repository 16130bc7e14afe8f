#pragma once
// Health of services on rt/semvs/health (keyed by service name, transient
// local, liveliness with a 1 s lease). HealthMonitor tracks what every
// service last said and whether its writer is still alive.
//
// Binding (issue 19, "readers trust only their bound writer"): a service name
// is bound to one participant, the writer of its health. A health sample is
// accepted only from a participant that announced itself in discovery as
// "semvs-<service>" (ServiceMain's name) and, while the bound writer is alive,
// only from that writer: a second writer claiming the same name is refused and
// named in `refused` (never two bound writers). When the bound writer is lost
// (death, hang past its lease) the next valid writer binds — a restarted
// service is healthy again as soon as its health arrives (within one lease).
// Every refused sample is counted (`ignored`). This is defence in depth beside
// DDS-Security: a stray or misconfigured participant cannot speak for a
// service; a hostile one that copies the name needs the security plugins.
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "semvs/dds/participant.h"

namespace semvs::dds {

// Liveliness: besides the DDS lease (MANUAL_BY_TOPIC, 1 s), HealthPublisher
// says the last health again every quarter lease from its own thread, and
// HealthMonitor takes a bound writer silent for a lease (silent_lease(), the
// liveliness lease of the health QoS profile, both ends) as lost: a dead,
// stopped or cut-off process is seen lost 0.75-1 s after the fault by every
// monitor. Fast DDS 2.9's own liveliness change came only at the participant
// lease (3 s then, 10 s now) in a domain of several participants (AUTOMATIC: every writer a
// reader knows is renewed whenever any participant asserts — eProsima/Fast-DDS
// #4373; MANUAL_BY_TOPIC measured no better here), so it is not relied upon.
class HealthPublisher {
 public:
  HealthPublisher(Participant& p, std::string service);
  ~HealthPublisher();
  HealthPublisher(const HealthPublisher&) = delete;
  HealthPublisher& operator=(const HealthPublisher&) = delete;
  void Publish(msg::LifecycleState lifecycle, msg::HealthLevel level, const std::string& message);

 private:
  void AssertLoop(std::chrono::nanoseconds period);

  std::string service_;
  Writer<msg::Health> writer_;
  uint64_t seq_ = 0;                  // guarded by mu_, like last_
  std::optional<msg::Health> last_;   // said again by AssertLoop
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread asserter_;
};

struct ServiceHealth {
  msg::Health last;
  bool alive = false;            // its health writer is alive
  Clock::time_point updated;
  // The participant (hex GUID prefix) this service is bound to: the writer
  // of its accepted health. Readers trust only that process (writer_binding.h).
  std::string writer;
  uint64_t ignored = 0;          // health samples for this name from any other writer
  std::string refused;           // why the last of those was ignored ("" = none)
};

const char* ToString(msg::HealthLevel level);
const char* ToString(msg::LifecycleState state);

class HealthMonitor {
 public:
  explicit HealthMonitor(Participant& p);
  // A bound writer with no health sample for this long is lost (top of this
  // file): the health profile's liveliness lease, 1 s when it is infinite.
  std::chrono::nanoseconds silent_lease() const { return silent_lease_; }
  ~HealthMonitor();

  std::map<std::string, ServiceHealth> Snapshot();
  // Waits until `service` is alive, ACTIVE and HEALTH_OK (or DEGRADED).
  bool WaitHealthy(const std::string& service, std::chrono::milliseconds timeout);
  // Waits until `service` is not alive (writer gone) — or timeout.
  bool WaitGone(const std::string& service, std::chrono::milliseconds timeout);
  bool IsHealthy(const std::string& service);
  // "" when `service` is healthy; else why not, after its name: "disappeared"
  // (never seen, or its writer lost), "reports error: <message>", "is <lifecycle>".
  std::string WhyNotHealthy(const std::string& service);
  // Waits until any health sample or liveliness change arrives (or timeout).
  bool WaitForChange(std::chrono::milliseconds timeout);
  // The hex GUID prefix of the participant `service` is bound to ("" = none yet).
  std::string BoundWriter(const std::string& service);
  // Health samples ignored because their writer may not speak for the service.
  uint64_t ignored_samples();
  // Whether a health sample for `service` from `writer` (hex GUID prefix)
  // passes the binding rules above — for readers of rt/semvs/health of their
  // own (the console's forwarding), without counting anything.
  bool MaySpeakFor(const std::string& service, const std::string& writer);

 private:
  struct Listener : fdds::DataReaderListener {
    HealthMonitor* owner;
    void on_data_available(fdds::DataReader* r) override;
    void on_liveliness_changed(fdds::DataReader* r, const fdds::LivelinessChangedStatus& s) override;
  };
  void Update(fdds::DataReader* r);
  // Binding rules (mu_ held); true when `h` from `writer` may update the service.
  bool Allowed(const std::string& name, const std::string& writer, std::string* why);
  bool Admit(const msg::Health& h, const std::string& writer);
  void RetryCandidates();
  std::string WhyNotHealthyLocked(const std::string& service);
  void Accept(const msg::Health& h, const std::string& writer);
  void LostWriter(const std::string& service);

  Participant& participant_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, ServiceHealth> services_;
  uint64_t generation_ = 0;
  std::map<std::string, std::string> service_of_writer_;  // publication handle (hex) -> service
  // A refused writer's last word, by service: promoted when the bound writer
  // is lost (a restarted service whose health came before the old lease ran out).
  struct Candidate {
    std::string writer;  // hex GUID prefix
    std::string handle;  // its health writer's publication handle (hex)
    msg::Health last;
  };
  std::map<std::string, Candidate> candidates_;
  uint64_t ignored_ = 0;
  Listener listener_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  std::chrono::nanoseconds silent_lease_{std::chrono::seconds(1)};
};

}  // namespace semvs::dds
