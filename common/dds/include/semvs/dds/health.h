#pragma once
// Health of services on rt/semvs/health (keyed by service name, transient
// local, liveliness with a 1 s lease). HealthMonitor tracks what every
// service last said and whether its writer is still alive.
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "semvs/dds/participant.h"

namespace semvs::dds {

class HealthPublisher {
 public:
  HealthPublisher(Participant& p, std::string service);
  void Publish(msg::LifecycleState lifecycle, msg::HealthLevel level, const std::string& message);

 private:
  std::string service_;
  Writer<msg::Health> writer_;
  uint64_t seq_ = 0;
};

struct ServiceHealth {
  msg::Health last;
  bool alive = false;            // its health writer is alive
  Clock::time_point updated;
};

const char* ToString(msg::HealthLevel level);
const char* ToString(msg::LifecycleState state);

class HealthMonitor {
 public:
  explicit HealthMonitor(Participant& p);
  ~HealthMonitor();

  std::map<std::string, ServiceHealth> Snapshot();
  // Waits until `service` is alive, ACTIVE and HEALTH_OK (or DEGRADED).
  bool WaitHealthy(const std::string& service, std::chrono::milliseconds timeout);
  // Waits until `service` is not alive (writer gone) — or timeout.
  bool WaitGone(const std::string& service, std::chrono::milliseconds timeout);
  bool IsHealthy(const std::string& service);
  // Waits until any health sample or liveliness change arrives (or timeout).
  bool WaitForChange(std::chrono::milliseconds timeout);

 private:
  struct Listener : fdds::DataReaderListener {
    HealthMonitor* owner;
    void on_data_available(fdds::DataReader* r) override;
    void on_liveliness_changed(fdds::DataReader* r, const fdds::LivelinessChangedStatus& s) override;
  };
  void Update(fdds::DataReader* r);

  Participant& participant_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, ServiceHealth> services_;
  uint64_t generation_ = 0;
  std::map<std::string, std::string> service_of_writer_;  // publication handle (hex) -> service
  Listener listener_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
};

}  // namespace semvs::dds
