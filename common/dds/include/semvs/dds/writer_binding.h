#pragma once
// "Readers trust only their bound writer" (issue 19): a consumer accepts a
// sample only when it was written by the process of the service it is bound
// to — the participant the HealthMonitor binds that service to (health.h) —
// and counts and ignores every other writer's sample. Defence in depth beside
// DDS-Security: a stray participant's frames, states or outputs change nothing.
//
// A process, not a participant: a service may write from a second participant
// of its own (imaging's zero-copy frames come from "semvs-imaging-zc"). For
// Fast DDS writers (vendor 01.0f) the process is the first 8 bytes of the GUID
// prefix (vendor, host, process id; the last 4 number the participant); for
// other vendors the whole prefix must match.
//
// The binding follows the monitor: when a service restarts (new GUID) its
// health rebinds it and its samples are accepted from then on; the old
// process's late samples are not.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

#include "semvs/dds/health.h"
#include "semvs/dds/participant.h"

namespace semvs::dds {

// True when the two hex GUID prefixes name the same process (see above).
bool SameWriterProcess(const std::string& a, const std::string& b);

class WriterBinding {
 public:
  // `service`: whose writer to trust; `what`: the samples, for the log
  // ("imaging frames"). `strict`: refuse everything while the service has no
  // bound writer (the supervisor, which requires its services healthy);
  // otherwise accept samples until a writer is bound (a service fed by a test
  // peer that publishes no health) — then only that one.
  WriterBinding(HealthMonitor& health, std::string service, std::string what, bool strict = true);

  // Consult with a sample's SampleInfo; counts what it refuses.
  bool Accept(const SampleInfo& info);
  bool AcceptWriter(const std::string& writer_prefix);

  // The hex GUID prefix of the bound writer ("" = none yet).
  std::string Bound() const { return health_.BoundWriter(service_); }
  uint64_t ignored() const { return ignored_.load(); }
  uint64_t accepted() const { return accepted_.load(); }
  const std::string& service() const { return service_; }
  const std::string& what() const { return what_; }
  // "imaging frames: 12 ignored from other writers (last 01...)" or "".
  std::string Describe() const;

 private:
  HealthMonitor& health_;
  std::string service_;
  std::string what_;
  bool strict_;
  std::atomic<uint64_t> ignored_{0};
  std::atomic<uint64_t> accepted_{0};
  mutable std::mutex mu_;
  std::string last_refused_;  // hex prefix of the last refused writer (mu_)
};

}  // namespace semvs::dds

namespace semvs::dds {

// Waits for the next valid sample of `reader` written by `binding`'s writer
// (others are counted and skipped); false at the timeout.
template <typename T>
bool WaitTakeBound(Reader<T>& reader, WriterBinding& binding, T* sample, std::chrono::milliseconds timeout,
                   SampleInfo* info = nullptr) {
  SampleInfo local;
  SampleInfo* si = info ? info : &local;
  const auto deadline = Clock::now() + timeout;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0 || !reader.WaitTake(sample, left, si)) return false;
    if (binding.Accept(*si)) return true;
  }
}

// Takes the next valid sample already queued and written by `binding`'s writer.
template <typename T>
bool TakeNextBound(Reader<T>& reader, WriterBinding& binding, T* sample) {
  SampleInfo info;
  while (reader.TakeNext(sample, &info))
    if (info.valid_data && binding.Accept(info)) return true;
  return false;
}

}  // namespace semvs::dds
